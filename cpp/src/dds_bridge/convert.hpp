#pragma once
// Conversions between Unitree's DDS messages (idl/, generated C structs) and the bridge's own
// types. Validation lives here: a state with a bad CRC, non-finite values, a non-unit quaternion or
// a hand state with too few motors is rejected with a reason (the caller counts it and goes on).

#include <cstdint>
#include <string>

#include "dds_bridge/bridge_config.hpp"
#include "dds_bridge/safety.hpp"

extern "C" {
#include "unitree_api.h"
#include "unitree_hg.h"
}

namespace egohumanoid::dds {

enum class StateReject { kNone, kCrc, kInvalid };

// LowState_ -> measured state + the body part of robot_state_t (hands are filled from HandState_).
StateReject decode_lowstate(const unitree_hg_msg_dds__LowState_& s, Measured& m, RobotState& out, std::string& why);

// HandState_ of one side (0 left, 1 right) -> hand_q / hand_dq in the project's order.
bool decode_handstate(const unitree_hg_msg_dds__HandState_& s, int side, const BridgeConfig& cfg, RobotState& out,
                      std::string& why);

// Outputs -> LowCmd_ (zeroed first; CRC set). arm_sdk: SDK 12-28 + weight in motor_cmd[29].q, header
// and motor modes 0 as Unitree's examples; lowcmd: all 29 with motor mode 1. mode_machine is copied
// from the robot's LowState_. stamp_us != 0 goes into reserve[0..1] (lock-step with the fake only).
void encode_lowcmd(const Outputs& o, const BridgeConfig& cfg, uint8_t mode_machine, int64_t stamp_us,
                   unitree_hg_msg_dds__LowCmd_& cmd);

// Outputs -> one hand's HandCmd_ (7 motors in DDS order; motors must point at 7 MotorCmd_).
void encode_handcmd(const Outputs& o, int side, const BridgeConfig& cfg, unitree_hg_msg_dds__MotorCmd_* motors,
                    unitree_hg_msg_dds__HandCmd_& cmd);

// Dex3 mode byte: id | status << 4 | timeout << 7 (status 0x01).
inline uint8_t dex3_mode(int id, bool timeout) {
  return static_cast<uint8_t>((id & 0x0F) | (0x01 << 4) | ((timeout ? 1 : 0) << 7));
}

}  // namespace egohumanoid::dds
