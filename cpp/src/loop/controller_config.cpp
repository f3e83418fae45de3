#include "loop/controller_config.hpp"

#include <filesystem>
#include <stdexcept>

#include "common/yaml_schema.hpp"

namespace egohumanoid {
namespace {

using yaml_schema::scalar;

yaml_schema::Setter<ControllerConfig> vec3(std::array<double, 3> ControllerConfig::*field) {
  return yaml_schema::list(field, "a list of 3 numbers");
}

const yaml_schema::Schema<ControllerConfig>& schema() {
  using C = ControllerConfig;
  static const yaml_schema::Schema<ControllerConfig> s = {
      {"model", {{"urdf", scalar(&C::urdf)}}},
      {"loop",
       {{"rate_hz", scalar(&C::rate_hz)},
        {"realtime_priority", scalar(&C::realtime_priority)},
        {"require_realtime", scalar(&C::require_realtime)},
        {"lock_memory", scalar(&C::lock_memory)},
        {"receive_priority", scalar(&C::receive_priority)},
        {"status_rate_hz", scalar(&C::status_rate_hz)}}},
      {"timeouts",
       {{"chunk_timeout_ms", scalar(&C::chunk_timeout_ms)},
        {"state_timeout_ms", scalar(&C::state_timeout_ms)},
        {"auto_start", scalar(&C::auto_start)},
        {"max_clock_jump_ms", scalar(&C::max_clock_jump_ms)}}},
      {"chunk",
       {{"max_overlap", scalar(&C::max_overlap)},
        {"max_age_ms", scalar(&C::max_age_ms)},
        {"max_future_ms", scalar(&C::max_future_ms)},
        {"max_wrist_translation_m", scalar(&C::max_wrist_translation_m)},
        {"max_wrist_rotation_rad", scalar(&C::max_wrist_rotation_rad)},
        {"max_delta_height_m", scalar(&C::max_delta_height_m)}}},
      {"locomotion",
       {{"vx_forward_m_s", scalar(&C::vx_forward_m_s)},
        {"vx_backward_m_s", scalar(&C::vx_backward_m_s)},
        {"vy_m_s", scalar(&C::vy_m_s)},
        {"yaw_rad_s", scalar(&C::yaw_rad_s)},
        {"max_accel_m_s2", scalar(&C::loco_max_accel)},
        {"max_jerk_m_s3", scalar(&C::loco_max_jerk)},
        {"base_height_m", scalar(&C::base_height_m)},
        {"min_base_height_m", scalar(&C::min_base_height_m)},
        {"max_base_height_m", scalar(&C::max_base_height_m)}}},
      {"workspace",
       {{"left_min_m", vec3(&C::left_min_m)},
        {"left_max_m", vec3(&C::left_max_m)},
        {"right_min_m", vec3(&C::right_min_m)},
        {"right_max_m", vec3(&C::right_max_m)}}},
      {"limits",
       {{"arm_max_vel_rad_s", scalar(&C::arm_max_vel_rad_s)},
        {"arm_max_acc_rad_s2", scalar(&C::arm_max_acc_rad_s2)},
        {"arm_max_jerk_rad_s3", scalar(&C::arm_max_jerk_rad_s3)},
        {"hand_max_vel_rad_s", scalar(&C::hand_max_vel_rad_s)},
        {"hand_max_acc_rad_s2", scalar(&C::hand_max_acc_rad_s2)},
        {"hand_max_jerk_rad_s3", scalar(&C::hand_max_jerk_rad_s3)},
        {"position_margin_rad", scalar(&C::position_margin_rad)}}},
      {"gains",
       {{"waist_kp", scalar(&C::waist_kp)},
        {"waist_kd", scalar(&C::waist_kd)},
        {"arm_kp", scalar(&C::arm_kp)},
        {"arm_kd", scalar(&C::arm_kd)},
        {"hand_kp", scalar(&C::hand_kp)},
        {"hand_kd", scalar(&C::hand_kd)},
        {"estop_kd", scalar(&C::estop_kd)}}},
      {"ik",
       {{"position_weight", scalar(&C::ik_position_weight)},
        {"orientation_weight", scalar(&C::ik_orientation_weight)},
        {"max_iterations", scalar(&C::ik_max_iterations)},
        {"max_attempts", scalar(&C::ik_max_attempts)},
        {"anti_windup", scalar(&C::ik_anti_windup)},
        {"windup_position_m", scalar(&C::ik_windup_pos_m)},
        {"windup_rotation_rad", scalar(&C::ik_windup_rot_rad)}}},
  };
  return s;
}

void validate(const ControllerConfig& c, const std::string& where) {
  auto req = [&](bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error(where + ": " + what);
  };
  req(c.rate_hz > 0 && c.rate_hz <= 5000, "loop.rate_hz must be in (0, 5000]");
  req(c.status_rate_hz > 0 && c.status_rate_hz <= c.rate_hz, "loop.status_rate_hz must be in (0, rate_hz]");
  req(c.chunk_timeout_ms > 0 && c.state_timeout_ms > 0 && c.max_clock_jump_ms > 0, "timeouts must be > 0");
  req(c.max_overlap >= 1, "chunk.max_overlap must be >= 1");
  req(c.min_base_height_m <= c.base_height_m && c.base_height_m <= c.max_base_height_m,
      "locomotion: need min_base_height_m <= base_height_m <= max_base_height_m");
  for (int i = 0; i < 3; ++i)
    req(c.left_min_m[i] < c.left_max_m[i] && c.right_min_m[i] < c.right_max_m[i],
        "workspace: each *_min_m must be below its *_max_m");
  req(c.arm_max_vel_rad_s > 0 && c.arm_max_acc_rad_s2 > 0 && c.arm_max_jerk_rad_s3 > 0 && c.hand_max_vel_rad_s > 0 &&
          c.hand_max_acc_rad_s2 > 0 && c.hand_max_jerk_rad_s3 > 0,
      "limits must be > 0");
  req(c.ik_max_iterations >= 1 && c.ik_max_attempts >= 1, "ik.max_iterations and ik.max_attempts must be >= 1");
  req(c.loco_max_accel > 0 && c.loco_max_jerk > 0, "locomotion accel/jerk limits must be > 0");
}

ControllerConfig from_node(const YAML::Node& root, const std::string& where) {
  static const std::map<std::string, std::string> retired = {
      {"chunk.num_steps",
       "is no longer a controller setting: the chunk length is chunk_length in config/action_space.yaml"}};
  ControllerConfig c;
  yaml_schema::apply(root, schema(), c, where, retired);
  validate(c, where);
  return c;
}

}  // namespace

ControllerConfig parse_controller_config(const std::string& text, const std::string& where) {
  return from_node(yaml_schema::load_text(text, where), where);
}

ControllerConfig load_controller_config(const std::string& path) {
  return from_node(yaml_schema::load_file(path, "controller config"), path);
}

std::string resolve_repo_path(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::path(path).is_absolute() || fs::exists(path)) return path;
  return (fs::path(EGO_SOURCE_DIR) / path).string();
}

}  // namespace egohumanoid
