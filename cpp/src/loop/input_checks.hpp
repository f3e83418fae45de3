#pragma once
// The checks every input of the control thread passes before it is handed over (LoopLinks), in one
// place for its two front ends: the LCM bridge (cpp/src/lcm_bridge/) and the in-process lock-step
// handle of the C ABI (cpp/capi/controller_capi.cpp). A rejected input is counted by the caller and
// never reaches the controller. No allocation; any thread.

#include <cstddef>
#include <cstdint>

#include "loop/messages.hpp"

namespace egohumanoid {

// True when s may be handed to the controller: every value finite, base_quat a unit quaternion
// (|q| within 1e-3 of 1, w x y z) and timestamp_us > 0. Otherwise false, with the reason written
// into why (n bytes, NUL-terminated; "non-finite value", "base_quat (...) is not a unit quaternion
// (w x y z)", "timestamp_us must be > 0").
bool check_robot_state(const RobotState& s, char* why, std::size_t n) noexcept;

// True when a chunk of num_steps x action_dim fits a ChunkMessage: action_dim == spec::kActionDim
// and 0 < num_steps <= kMaxChunkSteps (the blender then checks the exact length).
bool chunk_shape_fits(int32_t num_steps, int32_t action_dim) noexcept;

// True when a chunk's step period [s] is finite and > 0.
bool chunk_step_period_ok(float step_period_s) noexcept;

}  // namespace egohumanoid
