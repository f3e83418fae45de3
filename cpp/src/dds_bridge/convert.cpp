#include "dds_bridge/convert.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "dds_bridge/crc.hpp"

namespace egohumanoid::dds {

StateReject decode_lowstate(const unitree_hg_msg_dds__LowState_& s, Measured& m, RobotState& out, std::string& why) {
  const uint32_t want = lowstate_crc(s);
  if (want != s.crc) {
    char b[96];
    std::snprintf(b, sizeof b, "LowState_ CRC 0x%08x, computed 0x%08x: dropped", s.crc, want);
    why = b;
    return StateReject::kCrc;
  }
  const auto& imu = s.imu_state;
  double n2 = 0;
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(imu.quaternion[i])) return why = "LowState_ IMU quaternion non-finite", StateReject::kInvalid;
    n2 += static_cast<double>(imu.quaternion[i]) * imu.quaternion[i];
  }
  if (std::abs(n2 - 1.0) > 1e-3)
    return why = "LowState_ IMU quaternion is not a unit quaternion", StateReject::kInvalid;
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(imu.gyroscope[i])) return why = "LowState_ IMU gyroscope non-finite", StateReject::kInvalid;
  for (int i = 0; i < kBody; ++i) {
    const auto& ms = s.motor_state[i];
    if (!std::isfinite(ms.q) || !std::isfinite(ms.dq) || !std::isfinite(ms.tau_est)) {
      char b[96];
      std::snprintf(b, sizeof b, "LowState_ motor %d has a non-finite q/dq/tau_est", i);
      why = b;
      return StateReject::kInvalid;
    }
  }
  for (std::size_t i = 0; i < static_cast<std::size_t>(kBody); ++i) {
    const auto& ms = s.motor_state[i];
    m.q[i] = out.q[i] = ms.q;
    m.dq[i] = out.dq[i] = ms.dq;
    out.tau[i] = ms.tau_est;
    m.temp[i] = {ms.temperature[0], ms.temperature[1]};
  }
  const double inv = 1.0 / std::sqrt(n2);
  for (std::size_t i = 0; i < 4; ++i) m.quat[i] = out.base_quat[i] = imu.quaternion[i] * inv;
  for (std::size_t i = 0; i < 3; ++i) m.gyro[i] = out.base_ang_vel[i] = imu.gyroscope[i];
  out.base_pos = {0, 0, 0};  // not measured by the robot (the fake's ground truth stays in the sim)
  out.base_lin_vel = {0, 0, 0};
  return StateReject::kNone;
}

bool decode_handstate(const unitree_hg_msg_dds__HandState_& s, int side, const BridgeConfig& cfg, RobotState& out,
                      std::string& why) {
  if (s.motor_state._length < 7 || s.motor_state._buffer == nullptr) {
    char b[96];
    std::snprintf(b, sizeof b, "HandState_ (%s) has %u motors, expected 7", side ? "right" : "left",
                  s.motor_state._length);
    why = b;
    return false;
  }
  const auto& order = side ? cfg.right_hand_motor_order : cfg.left_hand_motor_order;
  for (int i = 0; i < 7; ++i) {
    const auto& ms = s.motor_state._buffer[i];
    if (!std::isfinite(ms.q) || !std::isfinite(ms.dq)) return why = "HandState_ motor q/dq non-finite", false;
  }
  for (int i = 0; i < 7; ++i) {
    const std::size_t j = static_cast<std::size_t>(7 * side + order[static_cast<std::size_t>(i)]);
    out.hand_q[j] = s.motor_state._buffer[i].q;
    out.hand_dq[j] = s.motor_state._buffer[i].dq;
  }
  return true;
}

void encode_lowcmd(const Outputs& o, const BridgeConfig& cfg, uint8_t mode_machine, int64_t stamp_us,
                   unitree_hg_msg_dds__LowCmd_& cmd) {
  std::memset(&cmd, 0, sizeof cmd);  // padding included: the CRC covers it
  const bool arm_sdk = cfg.mode == "arm_sdk";
  cmd.mode_pr = 0;
  cmd.mode_machine = arm_sdk ? 0 : mode_machine;
  for (int i = arm_sdk ? kUpperFirst : 0; i < kBody; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    auto& mc = cmd.motor_cmd[i];
    mc.mode = arm_sdk ? 0 : 1;
    mc.q = static_cast<float>(o.q[k]);
    mc.dq = static_cast<float>(o.dq[k]);
    mc.tau = 0.0f;
    mc.kp = static_cast<float>(o.kp[k]);
    mc.kd = static_cast<float>(o.kd[k]);
  }
  if (arm_sdk) cmd.motor_cmd[29].q = static_cast<float>(o.weight);
  if (stamp_us != 0) {
    cmd.reserve[0] = static_cast<uint32_t>(static_cast<uint64_t>(stamp_us) & 0xFFFFFFFFu);
    cmd.reserve[1] = static_cast<uint32_t>(static_cast<uint64_t>(stamp_us) >> 32);
  }
  cmd.crc = lowcmd_crc(cmd);
}

void encode_handcmd(const Outputs& o, int side, const BridgeConfig& cfg, unitree_hg_msg_dds__MotorCmd_* motors,
                    unitree_hg_msg_dds__HandCmd_& cmd) {
  std::memset(&cmd, 0, sizeof cmd);
  const auto& order = side ? cfg.right_hand_motor_order : cfg.left_hand_motor_order;
  for (int i = 0; i < 7; ++i) {
    const std::size_t j = static_cast<std::size_t>(7 * side + order[static_cast<std::size_t>(i)]);
    auto& mc = motors[i];
    std::memset(&mc, 0, sizeof mc);
    mc.mode = dex3_mode(i, cfg.hand_timeout_bit);
    if (!o.hands_stop) {
      mc.q = static_cast<float>(o.hand_q[j]);
      mc.kp = static_cast<float>(o.hand_kp[j]);
      mc.kd = static_cast<float>(o.hand_kd[j]);
    }
  }
  cmd.motor_cmd._length = cmd.motor_cmd._maximum = 7;
  cmd.motor_cmd._buffer = motors;
  cmd.motor_cmd._release = false;
}

}  // namespace egohumanoid::dds
