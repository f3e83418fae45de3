#include "egohumanoid/blender.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace egohumanoid {

namespace {
constexpr int D = spec::kActionDim;

bool is_blended_continuous(int d) { return !spec::is_discrete(d); }

// Snap a discrete value to its allowed value (the check already bounded the distance).
float snap(float v) { return std::nearbyint(v); }

int64_t floor_div(int64_t a, int64_t b) {
  int64_t q = a / b;
  if (a % b != 0 && ((a < 0) != (b < 0))) --q;
  return q;
}
}  // namespace

ChunkBlender::ChunkBlender(const BlenderConfig& config) : config_(config) {
  validate_rules(config_.rules);
  if (config_.max_overlap < 1) {
    throw std::invalid_argument("BlenderConfig.max_overlap: must be >= 1, got " + std::to_string(config_.max_overlap));
  }
  period_us_ = period_us(config_.rules.step_period_s);
  plan_.assign(static_cast<size_t>(config_.rules.chunk_length) * D, 0.0f);
  scratch_.assign(plan_.size(), 0.0f);
}

int64_t ChunkBlender::grid_step(int64_t t_us) const noexcept { return floor_div(t_us - g0_us_, period_us_); }

SubmitResult ChunkBlender::submit(const ChunkView& c, int64_t t_now_us) noexcept {
  SubmitResult res;
  ++counters_.received;
  res.reason = check_chunk(c, config_.rules, counters_.last_seq, t_now_us);
  if (res.reason != RejectReason::kNone) {
    ++counters_.rejected;
    ++counters_.by_reason[static_cast<int>(res.reason)];
    return res;
  }
  const int n = c.num_steps;
  const int64_t k = elapsed_steps(c.t_obs_us, t_now_us, config_.rules.step_period_s);  // 0 <= k < n (checked)
  const int new_rem = static_cast<int>(n - std::max<int64_t>(k, 0));
  const int first_new = static_cast<int>(std::max<int64_t>(k, 0));  // t_obs may lead t_now by the tolerance

  // Is there a running plan covering the step that contains t_now?
  int old_rem = 0;
  int64_t s_now = 0;
  if (plan_len_ > 0) {
    s_now = grid_step(t_now_us);
    const int64_t rem = plan_first_ + plan_len_ - s_now;
    if (s_now >= plan_first_ && rem > 0) old_rem = static_cast<int>(rem);
  }
  if (old_rem == 0) {
    // Start a new grid on this chunk's own: step s is [t_obs + s*P, t_obs + (s+1)*P). A t_obs
    // ahead of t_now (clock skew within future_tolerance_us) anchors at t_now instead, so the
    // plan's first action covers t_now (anchored at t_obs, t_now would fall before the plan).
    g0_us_ = std::min(c.t_obs_us, t_now_us);
    s_now = first_new;
    ++epoch_;
    handed_any_ = false;
    ++counters_.reanchored;
  }
  const int m = std::min({old_rem, new_rem, config_.max_overlap});

  float* out = scratch_.data();
  if (m >= 2) {
    const float* old = plan_.data() + static_cast<std::ptrdiff_t>(s_now - plan_first_) * D;
    for (int i = 0; i < m; ++i) {
      const double wn = weight_new(i, m);
      const double wo = 1.0 - wn;
      const bool take_new = switch_to_new(i, m);
      const float* a_old = old + static_cast<std::ptrdiff_t>(i) * D;
      const float* a_new = c.row(first_new + i);
      float* o = out + static_cast<std::ptrdiff_t>(i) * D;
      for (int d = 0; d < D; ++d) {
        if (is_blended_continuous(d)) {
          o[d] = static_cast<float>(wo * static_cast<double>(a_old[d]) + wn * static_cast<double>(a_new[d]));
        } else {
          o[d] = take_new ? snap(a_new[d]) : a_old[d];
        }
      }
    }
    ++counters_.blended;
  }
  for (int i = (m >= 2 ? m : 0); i < new_rem; ++i) {  // after the overlap: the new chunk as is
    const float* a_new = c.row(first_new + i);
    float* o = out + static_cast<std::ptrdiff_t>(i) * D;
    for (int d = 0; d < D; ++d) o[d] = spec::is_discrete(d) ? snap(a_new[d]) : a_new[d];
  }
  plan_.swap(scratch_);  // vectors of equal capacity: pointer swap, no allocation
  plan_first_ = s_now;
  plan_len_ = new_rem;
  exhausted_counted_ = false;

  ++counters_.accepted;
  counters_.last_seq = c.seq;
  counters_.last_k = k;
  counters_.last_m = m;
  res.k = k;
  res.m = m;
  res.first_step = s_now;
  return res;
}

void ChunkBlender::next_action(int64_t t_now_us, StepAction& out) noexcept {
  out.available = false;
  out.new_step = false;
  out.epoch = epoch_;
  if (plan_len_ == 0) return;
  const int64_t s = grid_step(t_now_us);
  out.step = s;
  out.step_start_us = g0_us_ + s * period_us_;
  if (s < plan_first_) return;
  if (s >= plan_first_ + plan_len_) {
    if (!exhausted_counted_) {
      ++counters_.exhausted;
      exhausted_counted_ = true;
    }
    return;
  }
  const float* row = plan_row(static_cast<int>(s - plan_first_));
  std::copy(row, row + D, out.action.begin());
  out.available = true;
  if (!handed_any_ || s != last_handed_) {
    if (handed_any_ && s > last_handed_ + 1) counters_.skipped_steps += s - last_handed_ - 1;
    // A step before the last handed one can only come with a clock that went backwards: hand it again.
    out.new_step = true;
    handed_any_ = true;
    last_handed_ = s;
  }
}

int ChunkBlender::remaining_steps(int64_t t_now_us) const noexcept {
  if (plan_len_ == 0) return 0;
  const int64_t s = std::max(grid_step(t_now_us), plan_first_);
  const int64_t rem = plan_first_ + plan_len_ - s;
  return rem > 0 ? static_cast<int>(rem) : 0;
}

void ChunkBlender::reset() noexcept {
  plan_len_ = 0;
  plan_first_ = 0;
  handed_any_ = false;
  exhausted_counted_ = false;
  counters_.last_seq = INT64_MIN;
}

}  // namespace egohumanoid
