#include "loop/smoother_limits.hpp"

#include <algorithm>
#include <stdexcept>

namespace egohumanoid {
namespace {

// One joint's smoothing limits: position range from the URDF, velocity the lower of the URDF's
// and the configured cap, acceleration and jerk from config.
JointLimit joint_limit(const JointLimits& urdf, double max_vel, double max_acc, double max_jerk, double feedforward) {
  JointLimit j;
  j.lower_rad = urdf.lower_rad;
  j.upper_rad = urdf.upper_rad;
  j.max_velocity_rad_s = urdf.velocity_rad_s > 0 ? std::min(max_vel, urdf.velocity_rad_s) : max_vel;
  j.max_acceleration_rad_s2 = max_acc;
  j.max_jerk_rad_s3 = max_jerk;
  j.velocity_feedforward = feedforward;
  return j;
}

}  // namespace

JointSmootherConfig smoother_config(const ControllerConfig& c, const RobotModel& m) {
  JointSmootherConfig s;
  s.control_period_s = c.period_s();
  s.limit_margin_rad = c.position_margin_rad;
  for (int sdk = spec::kWaistFirst; sdk < spec::kWaistFirst + kSmoothedBodyJoints; ++sdk)
    s.joints[static_cast<size_t>(smoothed_body_index(sdk))] =
        joint_limit(m.body_limits(sdk), c.arm_max_vel_rad_s, c.arm_max_acc_rad_s2, c.arm_max_jerk_rad_s3, 1.0);
  if (!m.has_hand_joints()) throw std::runtime_error(m.origin() + ": the model has no Dex3 hand joints");
  for (int h = 0; h < spec::kNumHandJoints; ++h)
    s.joints[static_cast<size_t>(smoothed_hand_index(h))] =
        joint_limit(m.hand_limits(h), c.hand_max_vel_rad_s, c.hand_max_acc_rad_s2, c.hand_max_jerk_rad_s3, 0.0);
  return s;
}

}  // namespace egohumanoid
