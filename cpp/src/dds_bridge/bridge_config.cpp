#include "dds_bridge/bridge_config.hpp"

#include <cmath>
#include <stdexcept>

#include "common/yaml_schema.hpp"

namespace egohumanoid::dds {
namespace {

using yaml_schema::scalar;

yaml_schema::Setter<BridgeConfig> order(std::array<int, 7> BridgeConfig::*field) {
  return yaml_schema::list(field, "a list of 7 indices 0-6");
}

const yaml_schema::Schema<BridgeConfig>& schema() {
  using C = BridgeConfig;
  static const yaml_schema::Schema<BridgeConfig> s = {
      {"dds",
       {{"domain_id", scalar(&C::domain_id)},
        {"network_interface", scalar(&C::network_interface)},
        {"mode", scalar(&C::mode)}}},
      {"model", {{"urdf", scalar(&C::urdf)}}},
      {"ramp",
       {{"soft_start_s", scalar(&C::soft_start_s)},
        {"ramp_out_s", scalar(&C::ramp_out_s)},
        {"rate_hz", scalar(&C::rate_hz)},
        {"status_rate_hz", scalar(&C::status_rate_hz)}}},
      {"guards",
       {{"max_joint_vel_rad_s", scalar(&C::max_joint_vel_rad_s)},
        {"max_tilt_rad", scalar(&C::max_tilt_rad)},
        {"max_gyro_rad_s", scalar(&C::max_gyro_rad_s)},
        {"max_winding_temp_c", scalar(&C::max_winding_temp_c)},
        {"max_casing_temp_c", scalar(&C::max_casing_temp_c)},
        {"state_timeout_ms", scalar(&C::state_timeout_ms)},
        {"on_lost_state", scalar(&C::on_lost_state)},
        {"damping_kd", scalar(&C::damping_kd)},
        {"command_timeout_ms", scalar(&C::command_timeout_ms)},
        {"max_step_rad", scalar(&C::max_step_rad)},
        {"max_kp", scalar(&C::max_kp)},
        {"max_kd", scalar(&C::max_kd)}}},
      {"hands",
       {{"enabled", scalar(&C::hands_enabled)},
        {"timeout_bit", scalar(&C::hand_timeout_bit)},
        {"left_motor_order", order(&C::left_hand_motor_order)},
        {"right_motor_order", order(&C::right_hand_motor_order)}}},
      {"locomotion",
       {{"enabled", scalar(&C::loco_enabled)},
        {"resend_period_ms", scalar(&C::loco_resend_period_ms)},
        {"min_period_ms", scalar(&C::loco_min_period_ms)},
        {"standing_height_m", scalar(&C::standing_height_m)},
        {"request_duration_s", scalar(&C::loco_request_duration_s)},
        {"startup_fsm_id", scalar(&C::loco_startup_fsm_id)},
        {"stand_height", scalar(&C::loco_stand_height)},
        {"max_vx_m_s", scalar(&C::loco_max_vx_m_s)},
        {"max_vy_m_s", scalar(&C::loco_max_vy_m_s)},
        {"max_yaw_rate_rad_s", scalar(&C::loco_max_yaw_rate_rad_s)},
        {"rpc_timeout_ms", scalar(&C::loco_rpc_timeout_ms)}}},
  };
  return s;
}

void check_order(const std::array<int, 7>& o, const char* name) {
  std::array<bool, 7> seen{};
  for (int i : o) {
    if (i < 0 || i > 6 || seen[static_cast<std::size_t>(i)])
      throw std::runtime_error(std::string("hands.") + name + " must be a permutation of 0-6");
    seen[static_cast<std::size_t>(i)] = true;
  }
}

}  // namespace

void validate(const BridgeConfig& c) {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error(what);
  };
  need(c.mode == "arm_sdk" || c.mode == "lowcmd", "dds.mode must be 'arm_sdk' or 'lowcmd'");
  need(c.domain_id >= 0 && c.domain_id <= 232, "dds.domain_id must be in [0, 232]");
  need(!c.network_interface.empty(), "dds.network_interface must name an interface (e.g. lo, eth0)");
  need(c.soft_start_s >= 0 && std::isfinite(c.soft_start_s), "ramp.soft_start_s must be >= 0");
  need(c.ramp_out_s >= 2.0, "ramp.ramp_out_s must be >= 2 s (Unitree's examples ramp the weight out over >= 2 s)");
  need(c.rate_hz > 0 && c.rate_hz <= 2000, "ramp.rate_hz must be in (0, 2000]");
  need(c.status_rate_hz > 0 && c.status_rate_hz <= c.rate_hz, "ramp.status_rate_hz must be in (0, rate_hz]");
  need(c.on_lost_state == "ramp_out" || c.on_lost_state == "damping",
       "guards.on_lost_state must be 'ramp_out' or 'damping'");
  for (double v : {c.max_joint_vel_rad_s, c.max_tilt_rad, c.max_gyro_rad_s, c.max_winding_temp_c, c.max_casing_temp_c,
                   c.state_timeout_ms, c.command_timeout_ms, c.max_step_rad, c.max_kp, c.max_kd})
    need(v > 0 && std::isfinite(v), "every guards.* threshold must be a positive number");
  need(c.damping_kd > 0 && c.damping_kd <= c.max_kd, "guards.damping_kd must be in (0, max_kd]");
  check_order(c.left_hand_motor_order, "left_motor_order");
  check_order(c.right_hand_motor_order, "right_motor_order");
  need(c.loco_min_period_ms >= 0 && c.loco_min_period_ms <= c.loco_resend_period_ms,
       "locomotion.min_period_ms must be in [0, resend_period_ms]");
  need(c.standing_height_m > 0.2 && c.standing_height_m < 1.2, "locomotion.standing_height_m must be in (0.2, 1.2) m");
  need(c.loco_request_duration_s > 0, "locomotion.request_duration_s must be > 0");
  need(c.loco_resend_period_ms > 0 && c.loco_resend_period_ms < 0.5e3 * c.loco_request_duration_s,
       "locomotion.resend_period_ms must be below half the request duration (re-sent well within it)");
}

BridgeConfig load_bridge_config(const std::string& path) {
  BridgeConfig c;
  yaml_schema::apply(yaml_schema::load_file(path, "bridge config"), schema(), c, path);
  validate(c);
  return c;
}

}  // namespace egohumanoid::dds
