#pragma once
// The joint smoother's limits for the G1 upper body (waist, arms, Dex3 hands), in one place for the
// controller, its tests and benchmarks: position range from the robot model (the URDF), velocity
// the lower of the URDF's and the configured cap, acceleration and jerk from the configuration
// (limits.* in config/controller.yaml), velocity feed-forward for the body joints only.

#include "egohumanoid/robot_model.hpp"
#include "loop/controller_config.hpp"
#include "smooth/smoother.hpp"

namespace egohumanoid {

// Throws std::runtime_error when the model has no Dex3 hand joints.
JointSmootherConfig smoother_config(const ControllerConfig& c, const RobotModel& m);

}  // namespace egohumanoid
