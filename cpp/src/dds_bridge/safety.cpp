#include "dds_bridge/safety.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "egohumanoid/robot_model.hpp"

namespace egohumanoid::dds {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::kWaiting: return "WAITING";
    case Phase::kRampIn: return "RAMP_IN";
    case Phase::kActive: return "ACTIVE";
    case Phase::kRampOut: return "RAMP_OUT";
    case Phase::kStopped: return "STOPPED";
    case Phase::kDamping: return "DAMPING";
  }
  return "?";
}

SafetyCore::SafetyCore(const BridgeConfig& cfg, const JointLimitsTable& limits) : cfg_(cfg), lim_(limits) {}

void SafetyCore::on_state(const Measured& m, int64_t t_us) {
  last_ = m;
  t_state_ = t_us;
  have_state_ = true;
  ++counters_.states;
}

bool SafetyCore::on_joint_command(const JointCommand& c, int64_t t_us, std::string& why) {
  auto finite = [](const auto& a) {
    return std::all_of(a.begin(), a.end(), [](double v) { return std::isfinite(v); });
  };
  if (!finite(c.q) || !finite(c.dq) || !finite(c.kp) || !finite(c.kd) || !finite(c.hand_q) || !finite(c.hand_kp) ||
      !finite(c.hand_kd)) {
    why = "joint command with a non-finite value";
    ++counters_.commands_rejected;
    return false;
  }
  cmd_ = c;
  t_cmd_ = t_us;
  have_cmd_ = true;
  ++counters_.commands;
  return true;
}

void SafetyCore::on_loco_command(const LocoCommand& c, int64_t) {
  if (std::isfinite(c.vx) && std::isfinite(c.vy) && std::isfinite(c.yaw_rate) && std::isfinite(c.base_height))
    loco_ = c;
}

void SafetyCore::request_stop(const std::string& reason, int64_t t_us) { trip(reason, t_us, false); }

void SafetyCore::trip(const std::string& reason, int64_t t_us, bool lost_state) {
  if (phase_ == Phase::kRampOut || phase_ == Phase::kStopped || phase_ == Phase::kDamping) return;
  trip_reason_ = reason;
  if (phase_ == Phase::kWaiting) {  // nothing was ever published: nothing to ramp out
    phase_ = Phase::kStopped;
    return;
  }
  if (lost_state && cfg_.on_lost_state == "damping") {
    phase_ = Phase::kDamping;
  } else {
    phase_ = Phase::kRampOut;
    weight_at_ramp_out_ = weight_;
  }
  t_phase_ = t_us;
}

void SafetyCore::check_guards(int64_t t_us) {
  if (!have_state_) return;
  char buf[160];
  if (static_cast<double>(t_us - t_state_) > cfg_.state_timeout_ms * 1e3) {
    std::snprintf(buf, sizeof buf, "rt/lowstate lost: no valid state for %.0f ms (guards.state_timeout_ms %.0f)",
                  static_cast<double>(t_us - t_state_) / 1e3, cfg_.state_timeout_ms);
    return trip(buf, t_us, true);
  }
  // Velocity: the joints the bridge commands (on arm_sdk the legs are Unitree's controller's).
  // Temperatures: every motor.
  const int first = cfg_.mode == "arm_sdk" ? kUpperFirst : 0;
  for (int i = 0; i < kBody; ++i) {
    const auto name = kBodyJointNames[static_cast<std::size_t>(i)];
    const std::size_t k = static_cast<std::size_t>(i);
    if (i >= first && std::abs(last_.dq[k]) > cfg_.max_joint_vel_rad_s) {
      std::snprintf(buf, sizeof buf, "joint velocity: %.*s at %.2f rad/s (guards.max_joint_vel_rad_s %.1f)",
                    static_cast<int>(name.size()), name.data(), last_.dq[k], cfg_.max_joint_vel_rad_s);
      return trip(buf, t_us, false);
    }
    if (last_.temp[k][1] > cfg_.max_winding_temp_c || last_.temp[k][0] > cfg_.max_casing_temp_c) {
      std::snprintf(buf, sizeof buf, "motor temperature: %.*s casing %d C winding %d C (limits %.0f / %.0f C)",
                    static_cast<int>(name.size()), name.data(), last_.temp[k][0], last_.temp[k][1],
                    cfg_.max_casing_temp_c, cfg_.max_winding_temp_c);
      return trip(buf, t_us, false);
    }
  }
  // Tilt: angle between the pelvis z axis and the world's (z component of R * e_z = 1 - 2(x^2 + y^2)).
  const auto& qt = last_.quat;
  const double cz = std::clamp(1.0 - 2.0 * (qt[1] * qt[1] + qt[2] * qt[2]), -1.0, 1.0);
  const double tilt = std::acos(cz);
  if (tilt > cfg_.max_tilt_rad) {
    std::snprintf(buf, sizeof buf, "IMU tilt %.2f rad (guards.max_tilt_rad %.2f)", tilt, cfg_.max_tilt_rad);
    return trip(buf, t_us, false);
  }
  const double g =
      std::sqrt(last_.gyro[0] * last_.gyro[0] + last_.gyro[1] * last_.gyro[1] + last_.gyro[2] * last_.gyro[2]);
  if (g > cfg_.max_gyro_rad_s) {
    std::snprintf(buf, sizeof buf, "IMU gyro %.2f rad/s (guards.max_gyro_rad_s %.1f)", g, cfg_.max_gyro_rad_s);
    return trip(buf, t_us, false);
  }
  if ((phase_ == Phase::kRampIn || phase_ == Phase::kActive) &&
      static_cast<double>(t_us - t_cmd_) > cfg_.command_timeout_ms * 1e3) {
    std::snprintf(buf, sizeof buf, "controller silent: no joint command for %.0f ms (guards.command_timeout_ms %.0f)",
                  static_cast<double>(t_us - t_cmd_) / 1e3, cfg_.command_timeout_ms);
    return trip(buf, t_us, false);
  }
}

void SafetyCore::limit_targets(BodyVec& q, const BodyVec& prev) {
  for (std::size_t i = cfg_.mode == "arm_sdk" ? kUpperFirst : 0; i < static_cast<std::size_t>(kBody); ++i) {
    const double c = std::clamp(q[i], lim_.lower[i], lim_.upper[i]);
    if (c != q[i]) ++counters_.targets_clamped;
    const double s = std::clamp(c, prev[i] - cfg_.max_step_rad, prev[i] + cfg_.max_step_rad);
    if (s != c) ++counters_.steps_limited;
    q[i] = s;
  }
}

Outputs SafetyCore::step(int64_t t_us, bool event) {
  Outputs out;
  check_guards(t_us);
  if (phase_ == Phase::kWaiting && have_state_ && have_cmd_ && t_us - t_state_ <= cfg_.state_timeout_ms * 1e3) {
    phase_ = Phase::kRampIn;
    t_phase_ = t_us;
    start_q_ = last_.q;
    sent_q_ = last_.q;
  }
  const std::size_t first = cfg_.mode == "arm_sdk" ? kUpperFirst : 0;
  switch (phase_) {
    case Phase::kWaiting:
    case Phase::kStopped: return out;
    case Phase::kDamping:
      if (event) return out;  // timer-driven only (rate_hz), whatever the controller still sends
      out.publish_body = true;
      out.q = sent_q_;
      out.kd.fill(cfg_.damping_kd);
      out.weight = weight_;
      return out;
    case Phase::kRampOut: {
      if (event) return out;  // timer-driven only (rate_hz)
      const double elapsed = static_cast<double>(t_us - t_phase_) * 1e-6;
      weight_ = std::max(0.0, weight_at_ramp_out_ - elapsed / cfg_.ramp_out_s);
      out.publish_body = true;
      out.q = sent_q_;
      for (std::size_t i = first; i < static_cast<std::size_t>(kBody); ++i) {
        out.kp[i] = std::clamp(cmd_.kp[i], 0.0, cfg_.max_kp);
        out.kd[i] = std::clamp(cmd_.kd[i], 0.0, cfg_.max_kd);
      }
      out.weight = weight_;
      if (weight_ <= 0.0) {  // ramped out: stop the hands, then nothing more
        out.publish_hands = cfg_.hands_enabled;
        out.hands_stop = true;
        phase_ = Phase::kStopped;
      }
      return out;
    }
    case Phase::kRampIn:
    case Phase::kActive: break;
  }
  out.loco_active = true;
  out.vx = std::clamp(loco_.vx, -cfg_.loco_max_vx_m_s, cfg_.loco_max_vx_m_s);
  out.vy = std::clamp(loco_.vy, -cfg_.loco_max_vy_m_s, cfg_.loco_max_vy_m_s);
  out.yaw_rate = std::clamp(loco_.yaw_rate, -cfg_.loco_max_yaw_rate_rad_s, cfg_.loco_max_yaw_rate_rad_s);
  out.base_height = loco_.base_height;
  if (!event) return out;
  // RampIn/Active, on a controller command: limited targets, weight and the measured->commanded blend.
  double alpha = 1.0;
  if (phase_ == Phase::kRampIn) {
    alpha =
        cfg_.soft_start_s > 0 ? std::min(1.0, static_cast<double>(t_us - t_phase_) * 1e-6 / cfg_.soft_start_s) : 1.0;
    if (alpha >= 1.0) phase_ = Phase::kActive;
  }
  weight_ = alpha;
  BodyVec q = cmd_.q;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kBody); ++i)
    q[i] = start_q_[i] + alpha * (cmd_.q[i] - start_q_[i]);
  if (cfg_.mode == "arm_sdk")  // legs belong to Unitree's controller: report, never command
    for (std::size_t i = 0; i < first; ++i) q[i] = last_.q[i];
  limit_targets(q, sent_q_);
  sent_q_ = q;
  out.publish_body = true;
  out.q = q;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kBody); ++i) {
    const bool owned = i >= first;
    const double kp = owned ? cmd_.kp[i] : 0.0, kd = owned ? cmd_.kd[i] : 0.0;
    out.kp[i] = std::clamp(kp, 0.0, cfg_.max_kp);
    out.kd[i] = std::clamp(kd, 0.0, cfg_.max_kd);
    if (out.kp[i] != kp || out.kd[i] != kd) ++counters_.gains_clamped;
    out.dq[i] = owned ? std::clamp(cmd_.dq[i], -lim_.velocity[i], lim_.velocity[i]) : 0.0;
  }
  out.weight = weight_;
  out.publish_hands = cfg_.hands_enabled;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kHand); ++i) {
    out.hand_q[i] = std::clamp(cmd_.hand_q[i], lim_.hand_lower[i], lim_.hand_upper[i]);
    out.hand_kp[i] = std::clamp(cmd_.hand_kp[i], 0.0, cfg_.max_kp);
    out.hand_kd[i] = std::clamp(cmd_.hand_kd[i], 0.0, cfg_.max_kd);
  }
  return out;
}

}  // namespace egohumanoid::dds
