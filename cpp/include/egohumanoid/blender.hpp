#pragma once
// ChunkBlender: the executing action sequence on an absolute 20 Hz grid, with the paper's latency
// compensation and linear blending of overlapping chunks.
//
// Grid. Step s covers [g0 + s*P, g0 + (s+1)*P), P = rules.step_period_s (integer microseconds).
// The anchor g0 is the t_obs (or t_now, when t_obs is ahead of it within the future tolerance)
// of the chunk that starts a plan when none is running (the first
// accepted chunk after construction or reset(), or the first after the plan ran out or the clock
// went backwards); the grid then stays fixed while chunks keep arriving, so the loop consumes
// actions at a steady 20 Hz whatever the phase of later observations.
//
// Accepting a chunk (seq, t_obs, N actions) at t_now:
//   k = floor((t_now - t_obs) / P)     actions 0..k-1 elapsed during inference: dropped.
//   s_now = floor((t_now - g0) / P)    the grid step containing t_now.
//   new[k + i] goes to grid step s_now + i (i = 0 .. N-k-1): assignment by order, the phase offset
//   between the chunk's own grid (t_obs + i*P) and the execution grid (under one P) is absorbed.
//   old_rem = steps of the running plan from s_now on (including s_now), new_rem = N - k,
//   m = min(old_rem, new_rem, max_overlap). For i in [0, m), m >= 2:
//     continuous dims (both wrist 6-vectors, delta height), a linear blend:
//       a(i) = w_old(i) * old[i] + w_new(i) * new[k + i],  w_old = 1 - i/(m-1),  w_new = i/(m-1)
//     discrete dims (locomotion bins, grippers) are switched, never averaged:
//       a(i) = old[i] while w_new(i) < 0.5, new[k + i] from the first i with w_new(i) >= 0.5,
//       i.e. from i >= (m-1)/2, the midpoint of the overlap (integer test 2*i >= m-1).
//   m <= 1 (no running plan, or one step of overlap): the new chunk is taken as is.
//   The new plan covers steps s_now .. s_now + N-k-1; the old remainder beyond the overlap is dropped.
// Since w_old(0) = 1, the plan keeps the action of the current step s_now (usually already handed
// to the integrator) whenever m >= 2; when m <= 1 and step s_now was already handed out, its new
// value is not executed (next_action reports each grid step once through `new_step`).
//
// Thread: not thread-safe; one thread (the control thread) calls submit() and next_action().
// Allocation: only in the constructor; submit/next_action/reset never allocate and never throw.

#include <array>
#include <cstdint>
#include <vector>

#include "egohumanoid/action_spec.hpp"
#include "egohumanoid/chunk.hpp"

namespace egohumanoid {

struct BlenderConfig {
  ChunkRules rules;      // acceptance rules; rules.step_period_s is the grid period
  int max_overlap = 10;  // cap on the blend length m [steps] (>= 1; 1 disables blending)
};

// Result of one submit().
struct SubmitResult {
  RejectReason reason = RejectReason::kNone;  // kNone: accepted
  int64_t k = 0;                              // actions dropped for latency (accepted chunks only)
  int m = 0;                                  // blend length actually used (0 or 1: the new chunk taken as is)
  int64_t first_step = 0;                     // grid step of the new plan's first action (= s_now)
  bool accepted() const { return reason == RejectReason::kNone; }
};

// The action for the grid step containing t.
struct StepAction {
  bool available = false;                        // false: no plan covers t (none yet, ran out, reset): the loop holds
  bool new_step = false;                         // true the first time this grid step is returned: integrate it now
  int64_t step = 0;                              // grid step index (restarts when the grid is re-anchored: see epoch)
  int64_t epoch = 0;                             // incremented each time the grid is re-anchored
  int64_t step_start_us = 0;                     // g0 + step * P [us]
  std::array<float, spec::kActionDim> action{};  // valid when available
};

struct BlenderCounters {
  int64_t received = 0;  // submit() calls
  int64_t accepted = 0;
  int64_t rejected = 0;                                // sum of by_reason[1..]
  std::array<int64_t, kNumRejectReasons> by_reason{};  // index = int(RejectReason); [0] unused
  int64_t blended = 0;                                 // accepted chunks blended with a running plan (m >= 2)
  int64_t reanchored = 0;                              // accepted chunks that started a new grid
  int64_t exhausted = 0;         // times next_action found the plan had run out (counted once per plan)
  int64_t skipped_steps = 0;     // grid steps never returned because next_action was not called in them
  int64_t last_seq = INT64_MIN;  // last accepted seq (INT64_MIN: none)
  int64_t last_k = 0;
  int last_m = 0;
};

class ChunkBlender {
 public:
  // Throws std::invalid_argument naming the bad field.
  explicit ChunkBlender(const BlenderConfig& config);

  // Validates `chunk` (rules in RejectReason order) and, if accepted, drops, blends and installs it.
  // Discrete values are snapped to their allowed value on copy. t_now_us: controller clock [us].
  SubmitResult submit(const ChunkView& chunk, int64_t t_now_us) noexcept;

  // The action for the grid step containing t_now_us (call once per control cycle).
  void next_action(int64_t t_now_us, StepAction& out) noexcept;

  // Steps left from the step containing t_now_us on (including it); 0 when none.
  int remaining_steps(int64_t t_now_us) const noexcept;

  // Forget the plan and the last seq (a new policy session may restart its numbering).
  void reset() noexcept;

  const BlenderCounters& counters() const noexcept { return counters_; }
  const BlenderConfig& config() const noexcept { return config_; }

  // Introspection (tests, status): the current plan, steps first_step .. first_step + length - 1.
  bool has_plan() const noexcept { return plan_len_ > 0; }
  int plan_length() const noexcept { return plan_len_; }
  int64_t plan_first_step() const noexcept { return plan_first_; }
  int64_t grid_anchor_us() const noexcept { return g0_us_; }
  const float* plan_row(int j) const noexcept {
    return plan_.data() + static_cast<std::ptrdiff_t>(j) * spec::kActionDim;
  }

  // w_new(i) = i / (m - 1) for m >= 2 (the paper's weights); w_old = 1 - w_new.
  static double weight_new(int i, int m) noexcept { return static_cast<double>(i) / static_cast<double>(m - 1); }
  // Discrete switch rule: the new value is taken at overlap index i iff w_new(i) >= 0.5.
  static bool switch_to_new(int i, int m) noexcept { return 2 * i >= m - 1; }

 private:
  int64_t grid_step(int64_t t_us) const noexcept;

  BlenderConfig config_;
  int64_t period_us_ = 0;
  std::vector<float> plan_;     // capacity chunk_length * 18, allocated once
  std::vector<float> scratch_;  // same; swapped with plan_ after a blend
  int plan_len_ = 0;
  int64_t plan_first_ = 0;
  int64_t g0_us_ = 0;
  int64_t epoch_ = 0;
  bool handed_any_ = false;  // a step of this epoch was returned
  int64_t last_handed_ = 0;  // last step returned in this epoch
  bool exhausted_counted_ = false;
  BlenderCounters counters_;
};

}  // namespace egohumanoid
