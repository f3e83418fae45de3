#pragma once
// The unified 18-D action space. Its sizes, offsets, rate and chunk length are generated from
// config/action_space.yaml (the source of truth, also read by python/egohumanoid/spec.py) into
// egohumanoid/generated/action_spec.hpp by `egohumanoid model generate`; this header adds what the
// YAML does not hold: the robot's joint counts, from the G1 tables. tests/python/test_spec.py checks
// C++ and Python agree through the C ABI.

#include "egohumanoid/generated/action_spec.hpp"
#include "egohumanoid/generated/g1_tables.hpp"

namespace egohumanoid::spec {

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
