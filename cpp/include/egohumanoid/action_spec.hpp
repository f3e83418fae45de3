#pragma once
// The unified 18-D action space. Mirror of config/action_space.yaml (the source of truth) and of
// python/egohumanoid/spec.py; tests/python/test_spec.py checks all three agree through the C ABI.

#include <cstddef>

#include "egohumanoid/generated/g1_tables.hpp"

namespace egohumanoid::spec {

inline constexpr int kActionDim = 18;
inline constexpr int kChunkLength = 50;
inline constexpr double kRateHz = 20.0;
inline constexpr double kStepPeriodS = 1.0 / kRateHz;  // [s]

// Field offsets, [start, start + size).
inline constexpr int kLeftWrist = 0;     // dx dy dz [m] in the wrist frame at t, rx ry rz [rad] rotation vector
inline constexpr int kRightWrist = 6;
inline constexpr int kWristSize = 6;
inline constexpr int kLocomotion = 12;   // vx, vy, yaw bins in {-1, 0, +1}
inline constexpr int kLocomotionSize = 3;
inline constexpr int kGripper = 15;      // left, right in {0 open, 1 closed}
inline constexpr int kGripperSize = 2;
inline constexpr int kDeltaHeight = 17;  // [m]

inline constexpr bool is_discrete(int dim) {
  return (dim >= kLocomotion && dim < kLocomotion + kLocomotionSize) ||
         (dim >= kGripper && dim < kGripper + kGripperSize);
}

// Default bin -> velocity mapping [m/s, rad/s]; the controller config may override.
inline constexpr double kVxForward = 0.2;
inline constexpr double kVxBackward = 0.1;
inline constexpr double kVy = 0.2;
inline constexpr double kYawRate = 0.3;

// Robot sizes (Unitree SDK order; hands left 7 then right 7 in Dex3 SDK order), generated from
// config/robot/g1.yaml (joint_groups).
inline constexpr int kNumBodyJoints = g1::kNumBodyJoints;  // 29
inline constexpr int kNumHandJoints = g1::kNumHandJoints;  // 14
inline constexpr int kArmDof = g1::kLeftArmSize;           // 7
inline constexpr int kLeftArmFirst = g1::kLeftArmFirst;    // left_shoulder_pitch .. left_wrist_yaw = 15..21
inline constexpr int kRightArmFirst = g1::kRightArmFirst;  // right_shoulder_pitch .. right_wrist_yaw = 22..28
inline constexpr int kWaistFirst = g1::kWaistFirst;        // waist_yaw, waist_roll, waist_pitch = 12..14
static_assert(g1::kRightArmSize == kArmDof, "both arms have the same number of joints");

}  // namespace egohumanoid::spec
