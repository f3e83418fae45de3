#pragma once
// Action chunks (policy -> controller) and the rules that accept or reject them.
//
// A chunk is `num_steps` actions of `action_dim` floats (row-major), computed by the policy from an
// observation taken at `t_obs_us`; action i is the motion over [t_obs + i*P, t_obs + (i+1)*P) with
// P = `step_period_s` (the delta D_i takes the wrist from T(t_obs + i*P) to T(t_obs + (i+1)*P)).
//
// Thread: plain data and pure functions; safe anywhere. No allocation.

#include <array>
#include <cstdint>

#include "egohumanoid/action_spec.hpp"

namespace egohumanoid {

// A non-owning view of one chunk, e.g. onto a decoded LCM egolcm::action_chunk_t or a Chunk.
struct ChunkView {
  int64_t seq = -1;                // strictly increasing per policy session
  int64_t t_obs_us = 0;            // time of the observation it was computed from [us, controller clock]
  double step_period_s = 0.0;      // time between consecutive actions [s]
  int num_steps = 0;               // rows
  int action_dim = 0;              // columns, must be spec::kActionDim
  const float* actions = nullptr;  // num_steps * action_dim floats, row-major

  const float* row(int i) const { return actions + static_cast<std::ptrdiff_t>(i) * action_dim; }
};

// An owning chunk of fixed capacity (no heap), e.g. one slot of the loop's receive queue.
struct Chunk {
  static constexpr int kMaxSteps = 64;
  int64_t seq = -1;
  int64_t t_obs_us = 0;
  double step_period_s = spec::kStepPeriodS;
  int num_steps = 0;
  std::array<float, kMaxSteps * spec::kActionDim> actions{};

  float* row(int i) { return actions.data() + static_cast<std::ptrdiff_t>(i) * spec::kActionDim; }
  ChunkView view() const { return {seq, t_obs_us, step_period_s, num_steps, spec::kActionDim, actions.data()}; }
};

// Why a chunk was rejected. Rules are checked in this order; the first that fails is reported and
// counted (one counter per reason). kNone means accepted.
enum class RejectReason : int {
  kNone = 0,
  kShape = 1,             // num_steps != ChunkRules::chunk_length, action_dim != 18, or no data
  kStale = 2,             // seq <= the last accepted seq (older than, or the same as, the current chunk)
  kFuture = 3,            // t_obs_us > t_now_us + future_tolerance_us
  kTooOld = 4,            // t_now_us - t_obs_us > max_obs_age_us, or every action already elapsed
  kStepPeriod = 5,        // |step_period_s - ChunkRules::step_period_s| > step_period_tolerance_s
  kNonFinite = 6,         // any NaN or infinity in the actions
  kDiscrete = 7,          // a locomotion bin not in {-1, 0, 1} or a gripper not in {0, 1}
  kWristTranslation = 8,  // |(dx, dy, dz)| of a wrist delta > max_wrist_translation_m
  kWristRotation = 9,     // |(rx, ry, rz)| of a wrist delta > max_wrist_rotation_rad
  kHeight = 10,           // |delta height| > max_delta_height_m
};
inline constexpr int kNumRejectReasons = 11;  // including kNone

// Short stable name ("shape", "stale", ...) for logs and the C ABI; "unknown" for bad values.
const char* reject_reason_name(RejectReason r);

// Acceptance rules; every bound is per action step.
struct ChunkRules {
  int chunk_length = spec::kChunkLength;      // required num_steps
  double step_period_s = spec::kStepPeriodS;  // required step period [s]; also the blender's grid
  double step_period_tolerance_s = 1e-4;      // [s]; the wire carries float32 (0.05f != 0.05)
  double max_wrist_translation_m = 0.05;      // per step, per wrist [m] (1 m/s at 20 Hz)
  double max_wrist_rotation_rad = 0.35;       // per step, per wrist [rad] (7 rad/s at 20 Hz)
  double max_delta_height_m = 0.02;           // per step [m] (0.4 m/s at 20 Hz)
  double discrete_tolerance = 1e-3;           // |value - nearest allowed value| accepted; snapped on copy
  int64_t max_obs_age_us = 1'000'000;         // t_now - t_obs beyond this: kTooOld [us]
  int64_t future_tolerance_us = 10'000;       // t_obs beyond t_now + this: kFuture [us] (clock skew)
};

// Throws std::invalid_argument naming the field when a rule is out of range (chunk_length < 1,
// non-positive period or bound, period not a whole number of microseconds, max age >= the
// duration of a chunk, ...).
void validate_rules(const ChunkRules& rules);

// Checks `c` against `rules` (order as in RejectReason). `last_seq` is the last accepted seq
// (INT64_MIN when none). Pure; no allocation.
RejectReason check_chunk(const ChunkView& c, const ChunkRules& rules, int64_t last_seq, int64_t t_now_us);

// a - b and a + b clamped to the int64 range (times from the wire may be anything).
int64_t saturating_sub(int64_t a, int64_t b);
int64_t saturating_add(int64_t a, int64_t b);

// The period in whole microseconds, round(P * 1e6); all grid arithmetic is integer on [us].
int64_t period_us(double step_period_s);
// The number of actions already elapsed since the observation, k = floor((t_now - t_obs) / P)
// (floor also for negative differences), computed on integer microseconds.
int64_t elapsed_steps(int64_t t_obs_us, int64_t t_now_us, double step_period_s);

}  // namespace egohumanoid
