#include "dds_bridge/bridge_config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>
#include <vector>

namespace egohumanoid::dds {
namespace {

using Setter = std::function<void(BridgeConfig&, const YAML::Node&)>;
template <class T>
Setter scalar(T BridgeConfig::*f) {
  return [f](BridgeConfig& c, const YAML::Node& n) { c.*f = n.as<T>(); };
}
Setter order(std::array<int, 7> BridgeConfig::*f) {
  return [f](BridgeConfig& c, const YAML::Node& n) {
    if (!n.IsSequence() || n.size() != 7) throw std::runtime_error("expected a list of 7 indices 0-6");
    for (std::size_t i = 0; i < 7; ++i) (c.*f)[i] = n[i].as<int>();
  };
}

const std::map<std::string, std::map<std::string, Setter>>& schema() {
  using C = BridgeConfig;
  static const std::map<std::string, std::map<std::string, Setter>> s = {
      {"dds", {{"domain_id", scalar(&C::domain_id)}, {"network_interface", scalar(&C::network_interface)},
               {"mode", scalar(&C::mode)}}},
      {"model", {{"urdf", scalar(&C::urdf)}}},
      {"ramp", {{"soft_start_s", scalar(&C::soft_start_s)}, {"ramp_out_s", scalar(&C::ramp_out_s)},
                {"rate_hz", scalar(&C::rate_hz)}, {"status_rate_hz", scalar(&C::status_rate_hz)}}},
      {"guards",
       {{"max_joint_vel_rad_s", scalar(&C::max_joint_vel_rad_s)}, {"max_tilt_rad", scalar(&C::max_tilt_rad)},
        {"max_gyro_rad_s", scalar(&C::max_gyro_rad_s)}, {"max_winding_temp_c", scalar(&C::max_winding_temp_c)},
        {"max_casing_temp_c", scalar(&C::max_casing_temp_c)}, {"state_timeout_ms", scalar(&C::state_timeout_ms)},
        {"on_lost_state", scalar(&C::on_lost_state)}, {"damping_kd", scalar(&C::damping_kd)},
        {"command_timeout_ms", scalar(&C::command_timeout_ms)}, {"max_step_rad", scalar(&C::max_step_rad)},
        {"max_kp", scalar(&C::max_kp)}, {"max_kd", scalar(&C::max_kd)}}},
      {"hands", {{"enabled", scalar(&C::hands_enabled)}, {"timeout_bit", scalar(&C::hand_timeout_bit)},
                 {"left_motor_order", order(&C::left_hand_motor_order)},
                 {"right_motor_order", order(&C::right_hand_motor_order)}}},
      {"locomotion",
       {{"enabled", scalar(&C::loco_enabled)}, {"resend_period_ms", scalar(&C::loco_resend_period_ms)},
        {"min_period_ms", scalar(&C::loco_min_period_ms)}, {"standing_height_m", scalar(&C::standing_height_m)},
        {"request_duration_s", scalar(&C::loco_request_duration_s)},
        {"startup_fsm_id", scalar(&C::loco_startup_fsm_id)}, {"stand_height", scalar(&C::loco_stand_height)},
        {"max_vx_m_s", scalar(&C::loco_max_vx_m_s)}, {"max_vy_m_s", scalar(&C::loco_max_vy_m_s)},
        {"max_yaw_rate_rad_s", scalar(&C::loco_max_yaw_rate_rad_s)},
        {"rpc_timeout_ms", scalar(&C::loco_rpc_timeout_ms)}}},
  };
  return s;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

template <class M>
std::string closest(const std::string& key, const M& known) {
  std::string best;
  std::size_t d = 1000;
  for (const auto& [k, v] : known) {
    // a key missing its unit suffix ("max_tilt" for "max_tilt_rad") is the likeliest typo
    const std::size_t e = k.rfind(key, 0) == 0 ? 0 : edit_distance(key, k);
    if (e < d) d = e, best = k;
  }
  return best;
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
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot read bridge config " + path + ": " + e.what());
  }
  BridgeConfig c;
  if (!root || root.IsNull()) return c;
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a mapping of sections");
  const auto& s = schema();
  for (const auto& sec : root) {
    const std::string name = sec.first.as<std::string>();
    auto it = s.find(name);
    if (it == s.end())
      throw std::runtime_error(path + ": unknown section '" + name + "' (did you mean '" + closest(name, s) + "'?)");
    if (!sec.second.IsMap()) throw std::runtime_error(path + ": section '" + name + "' must be a mapping");
    for (const auto& kv : sec.second) {
      const std::string key = kv.first.as<std::string>();
      auto k = it->second.find(key);
      if (k == it->second.end())
        throw std::runtime_error(path + ": unknown key '" + name + "." + key + "' (did you mean '" + name + "." +
                                 closest(key, it->second) + "'?)");
      try {
        k->second(c, kv.second);
      } catch (const std::exception& e) {
        throw std::runtime_error(path + ": " + name + "." + key + ": " + e.what());
      }
    }
  }
  validate(c);
  return c;
}

}  // namespace egohumanoid::dds
