#pragma once
// The controller's configuration (config/controller.yaml). Plain struct with defaults; every field
// carries its unit. load_controller_config() rejects unknown keys, naming the closest known one.

#include <array>
#include <string>

namespace egohumanoid {

struct ControllerConfig {
  // model
  std::string urdf = "models/g1/g1_29dof_dex3.urdf";  // relative to the repository root or absolute

  // loop
  double rate_hz = 500.0;         // control rate [Hz]
  int realtime_priority = 80;     // SCHED_FIFO priority to request (0: don't)
  bool require_realtime = false;  // refuse to start without SCHED_FIFO
  int receive_priority = 0;       // SCHED_FIFO priority of the LCM receive threads (0: don't); reported, not required
  bool lock_memory = false;       // mlockall + prefault stack and heap (real hardware); reported, not required
  double status_rate_hz = 50.0;   // status publish rate [Hz]

  // timeouts
  double chunk_timeout_ms = 90.0;   // RUNNING -> HOLD without a fresh chunk for this long [ms]
  double state_timeout_ms = 50.0;   // robot state older than this is stale [ms]
  bool auto_start = true;           // IDLE -> RUNNING on the first valid chunk
  double max_clock_jump_ms = 50.0;  // sim clock ticks further ahead are rejected unless confirmed [ms]

  // chunk validation and blending (the chunk length is spec::kChunkLength, from config/action_space.yaml)
  int max_overlap = 10;  // [steps]
  double max_age_ms = 1000.0;
  double max_future_ms = 50.0;
  double max_wrist_translation_m = 0.05;  // per step
  double max_wrist_rotation_rad = 0.35;   // per step
  double max_delta_height_m = 0.03;       // per step

  // locomotion
  double vx_forward_m_s = 0.2;
  double vx_backward_m_s = 0.1;
  double vy_m_s = 0.2;
  double yaw_rad_s = 0.3;
  double loco_max_accel = 1.0;  // [m/s^2] and [rad/s^2]
  double loco_max_jerk = 5.0;   // [m/s^3] and [rad/s^3]
  double base_height_m = 0.75;
  double min_base_height_m = 0.45;
  double max_base_height_m = 0.80;

  // workspace clamp of the wrist targets, base frame [m]
  std::array<double, 3> left_min_m{-0.10, -0.10, -0.45};
  std::array<double, 3> left_max_m{0.65, 0.75, 0.45};
  std::array<double, 3> right_min_m{-0.10, -0.75, -0.45};
  std::array<double, 3> right_max_m{0.65, 0.10, 0.45};

  // joint-space smoothing limits
  double arm_max_vel_rad_s = 3.0;
  double arm_max_acc_rad_s2 = 20.0;
  double arm_max_jerk_rad_s3 = 400.0;
  double hand_max_vel_rad_s = 5.0;
  double hand_max_acc_rad_s2 = 50.0;
  double hand_max_jerk_rad_s3 = 1000.0;
  double position_margin_rad = 0.01;

  // PD gains of the joint command
  double waist_kp = 200.0, waist_kd = 5.0;
  double arm_kp = 80.0, arm_kd = 3.0;
  double hand_kp = 5.0, hand_kd = 0.2;
  double estop_kd = 3.0;

  // IK weights
  double ik_position_weight = 1.0;
  double ik_orientation_weight = 0.5;
  int ik_max_iterations = 150;      // per solve, all attempts (bounds the cycle time)
  int ik_max_attempts = 1;          // 1: warm start only (no jumps to another IK branch)
  bool ik_anti_windup = true;       // unreachable: re-anchor that wrist's target at the reached pose
  double ik_windup_pos_m = 0.005;   //   when the closest solution is this far off [m]
  double ik_windup_rot_rad = 0.05;  //   or this far off [rad]

  double period_s() const { return 1.0 / rate_hz; }
};

// Parse a YAML file. Throws std::runtime_error with file, key and a suggestion on bad input.
ControllerConfig load_controller_config(const std::string& path);
// Parse YAML text (for tests).
ControllerConfig parse_controller_config(const std::string& yaml_text, const std::string& where = "<string>");
// Resolve a path relative to the repository root (EGO_SOURCE_DIR) unless absolute or existing.
std::string resolve_repo_path(const std::string& path);

}  // namespace egohumanoid
