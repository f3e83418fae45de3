#pragma once
// Plain, fixed-size message structs used inside the controller (the LCM bridge converts the wire
// types in lcm_types/ to and from these). Trivially copyable so they pass through SpscQueue.
// Joint order: Unitree SDK (29 body joints); hands left 7 then right 7 (Dex3 SDK order).

#include <array>
#include <cstdint>

#include "egohumanoid/action_spec.hpp"

namespace egohumanoid {

using BodyVec = std::array<double, spec::kNumBodyJoints>;
using HandVec = std::array<double, spec::kNumHandJoints>;

struct RobotState {
  int64_t timestamp_us = 0;                     // capture time [us] on the controller's clock base
  BodyVec q{}, dq{}, tau{};                     // [rad], [rad/s], [N m]
  HandVec hand_q{}, hand_dq{};                  // [rad], [rad/s]
  std::array<double, 3> base_pos{};             // world [m]
  std::array<double, 4> base_quat{1, 0, 0, 0};  // world, w x y z
  std::array<double, 3> base_lin_vel{};         // world [m/s]
  std::array<double, 3> base_ang_vel{};         // pelvis frame [rad/s]
};

struct JointCommand {
  int64_t timestamp_us = 0;
  int64_t seq = 0;                // numbered by the control thread (deterministic in lock-step)
  BodyVec q{}, dq{}, kp{}, kd{};  // targets [rad], [rad/s], gains
  HandVec hand_q{}, hand_kp{}, hand_kd{};
};

struct LocoCommand {
  int64_t timestamp_us = 0;
  int64_t seq = 0;
  double vx = 0, vy = 0, yaw_rate = 0;  // base frame [m/s], [rad/s]
  double base_height = 0;               // [m]
};

// An action chunk as received (capacity kMaxChunkSteps; the blender checks the shape it expects).
inline constexpr int kMaxChunkSteps = 64;
struct ChunkMessage {
  int64_t seq = 0;
  int64_t obs_timestamp_us = 0;      // observation the chunk was computed from [us]
  int64_t publish_timestamp_us = 0;  // [us], the policy's clock
  int64_t receive_timestamp_us = 0;  // [us], when the bridge decoded it (controller clock)
  int64_t handoff_mono_us = 0;       // [us] monotonic, when the bridge handed it to the control thread
  float step_period_s = 0.05f;
  int32_t num_steps = 0;  // rows: the wire field action_chunk_t.num_steps (spec::kChunkLength when valid)
  int32_t action_dim = 0;
  std::array<float, kMaxChunkSteps * spec::kActionDim> actions{};  // row-major [step][dim]
};

enum class OperatorAction : int8_t { kStart = 1, kHold = 2, kEstop = 3, kReset = 4 };

struct OperatorCommand {
  int64_t timestamp_us = 0;
  OperatorAction action = OperatorAction::kHold;
};

enum class Mode : int8_t { kIdle = 0, kRunning = 1, kHold = 2, kFault = 3, kEstop = 4 };
const char* mode_name(Mode m);

}  // namespace egohumanoid
