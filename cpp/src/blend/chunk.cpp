#include "egohumanoid/chunk.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace egohumanoid {

const char* reject_reason_name(RejectReason r) {
  switch (r) {
    case RejectReason::kNone: return "none";
    case RejectReason::kShape: return "shape";
    case RejectReason::kStale: return "stale";
    case RejectReason::kFuture: return "future";
    case RejectReason::kTooOld: return "too_old";
    case RejectReason::kStepPeriod: return "step_period";
    case RejectReason::kNonFinite: return "nonfinite";
    case RejectReason::kDiscrete: return "discrete";
    case RejectReason::kWristTranslation: return "wrist_translation";
    case RejectReason::kWristRotation: return "wrist_rotation";
    case RejectReason::kHeight: return "height";
  }
  return "unknown";
}

int64_t period_us(double step_period_s) { return std::llround(step_period_s * 1e6); }

int64_t saturating_sub(int64_t a, int64_t b) {
  int64_t d;
  if (__builtin_sub_overflow(a, b, &d)) return b < 0 ? INT64_MAX : INT64_MIN;
  return d;
}

int64_t saturating_add(int64_t a, int64_t b) {
  int64_t s;
  if (__builtin_add_overflow(a, b, &s)) return b > 0 ? INT64_MAX : INT64_MIN;
  return s;
}

int64_t elapsed_steps(int64_t t_obs_us, int64_t t_now_us, double step_period_s) {
  const int64_t p = period_us(step_period_s);
  const int64_t d = saturating_sub(t_now_us, t_obs_us);
  int64_t q = d / p;
  if (d % p != 0 && d < 0) --q;  // floor, not truncation
  return q;
}

namespace {
void require(bool ok, const char* field, const std::string& what) {
  if (!ok) throw std::invalid_argument(std::string("ChunkRules.") + field + ": " + what);
}
}  // namespace

void validate_rules(const ChunkRules& r) {
  require(r.chunk_length >= 1, "chunk_length", "must be >= 1, got " + std::to_string(r.chunk_length));
  require(std::isfinite(r.step_period_s) && r.step_period_s >= 1e-3, "step_period_s",
          "must be finite and >= 0.001 s, got " + std::to_string(r.step_period_s));
  require(std::abs(r.step_period_s * 1e6 - static_cast<double>(period_us(r.step_period_s))) < 1e-3, "step_period_s",
          "must be a whole number of microseconds");
  require(std::isfinite(r.step_period_tolerance_s) && r.step_period_tolerance_s >= 0, "step_period_tolerance_s",
          "must be finite and >= 0");
  require(std::isfinite(r.max_wrist_translation_m) && r.max_wrist_translation_m > 0, "max_wrist_translation_m",
          "must be finite and > 0");
  require(std::isfinite(r.max_wrist_rotation_rad) && r.max_wrist_rotation_rad > 0, "max_wrist_rotation_rad",
          "must be finite and > 0");
  require(std::isfinite(r.max_delta_height_m) && r.max_delta_height_m > 0, "max_delta_height_m",
          "must be finite and > 0");
  require(std::isfinite(r.discrete_tolerance) && r.discrete_tolerance >= 0 && r.discrete_tolerance < 0.5,
          "discrete_tolerance", "must be in [0, 0.5)");
  require(r.max_obs_age_us >= 0, "max_obs_age_us", "must be >= 0");
  require(r.max_obs_age_us < period_us(r.step_period_s) * r.chunk_length, "max_obs_age_us",
          "must be shorter than one chunk (chunk_length * step_period_s), else accepted chunks could be all elapsed");
  require(r.future_tolerance_us >= 0, "future_tolerance_us", "must be >= 0");
}

namespace {
// Distance of v to the nearest of the allowed discrete values.
double discrete_distance(int dim, float v) {
  const double x = v;
  if (dim >= spec::kLocomotion && dim < spec::kLocomotion + spec::kLocomotionSize) {
    return std::min({std::abs(x + 1.0), std::abs(x), std::abs(x - 1.0)});
  }
  return std::min(std::abs(x), std::abs(x - 1.0));
}

double norm3(const float* p) {
  const double a = p[0], b = p[1], c = p[2];
  return std::sqrt(a * a + b * b + c * c);
}
}  // namespace

RejectReason check_chunk(const ChunkView& c, const ChunkRules& r, int64_t last_seq, int64_t t_now_us) {
  if (c.actions == nullptr || c.num_steps != r.chunk_length || c.action_dim != spec::kActionDim) {
    return RejectReason::kShape;
  }
  if (c.seq <= last_seq) return RejectReason::kStale;
  // Times come off the wire: saturating arithmetic (any int64 t_obs is rejected, never overflows).
  if (c.t_obs_us > saturating_add(t_now_us, r.future_tolerance_us)) return RejectReason::kFuture;
  if (saturating_sub(t_now_us, c.t_obs_us) > r.max_obs_age_us) return RejectReason::kTooOld;
  const int64_t k = elapsed_steps(c.t_obs_us, t_now_us, r.step_period_s);
  if (k >= c.num_steps) return RejectReason::kTooOld;
  if (!(std::abs(c.step_period_s - r.step_period_s) <= r.step_period_tolerance_s)) return RejectReason::kStepPeriod;
  const int n = c.num_steps * c.action_dim;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(c.actions[i])) return RejectReason::kNonFinite;
  }
  for (int s = 0; s < c.num_steps; ++s) {
    const float* a = c.row(s);
    for (int d = spec::kLocomotion; d < spec::kGripper + spec::kGripperSize; ++d) {
      if (discrete_distance(d, a[d]) > r.discrete_tolerance) return RejectReason::kDiscrete;
    }
  }
  for (int s = 0; s < c.num_steps; ++s) {
    const float* a = c.row(s);
    if (norm3(a + spec::kLeftWrist) > r.max_wrist_translation_m ||
        norm3(a + spec::kRightWrist) > r.max_wrist_translation_m) {
      return RejectReason::kWristTranslation;
    }
  }
  for (int s = 0; s < c.num_steps; ++s) {
    const float* a = c.row(s);
    if (norm3(a + spec::kLeftWrist + 3) > r.max_wrist_rotation_rad ||
        norm3(a + spec::kRightWrist + 3) > r.max_wrist_rotation_rad) {
      return RejectReason::kWristRotation;
    }
  }
  for (int s = 0; s < c.num_steps; ++s) {
    if (std::abs(static_cast<double>(c.row(s)[spec::kDeltaHeight])) > r.max_delta_height_m)
      return RejectReason::kHeight;
  }
  return RejectReason::kNone;
}

}  // namespace egohumanoid
