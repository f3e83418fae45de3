#include "loop/input_checks.hpp"

#include <cmath>
#include <cstdio>

namespace egohumanoid {
namespace {

template <std::size_t N>
bool all_finite(const std::array<double, N>& a) noexcept {
  for (double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

bool check_robot_state(const RobotState& s, char* why, std::size_t n) noexcept {
  auto say = [&](const char* msg) {
    if (why != nullptr && n > 0) std::snprintf(why, n, "%s", msg);
    return false;
  };
  if (!all_finite(s.q) || !all_finite(s.dq) || !all_finite(s.tau) || !all_finite(s.hand_q) || !all_finite(s.hand_dq) ||
      !all_finite(s.base_pos) || !all_finite(s.base_quat) || !all_finite(s.base_lin_vel) || !all_finite(s.base_ang_vel))
    return say("non-finite value");
  const auto& q = s.base_quat;
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(qn - 1.0) > 1e-3) {
    if (why != nullptr && n > 0)
      std::snprintf(why, n, "base_quat (%g, %g, %g, %g) is not a unit quaternion (w x y z)", q[0], q[1], q[2], q[3]);
    return false;
  }
  if (s.timestamp_us <= 0) return say("timestamp_us must be > 0");
  return true;
}

bool chunk_shape_fits(int32_t num_steps, int32_t action_dim) noexcept {
  return action_dim == spec::kActionDim && num_steps > 0 && num_steps <= kMaxChunkSteps;
}

bool chunk_step_period_ok(float step_period_s) noexcept { return std::isfinite(step_period_s) && step_period_s > 0; }

}  // namespace egohumanoid
