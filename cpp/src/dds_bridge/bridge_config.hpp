#pragma once
// Configuration of ego_dds_bridge (config/dds_bridge.yaml; every key optional, unknown keys rejected
// with the closest known one). Units are in the names. The guard thresholds are those of public
// deployments; config/dds_bridge.yaml names the source of each.

#include <array>
#include <string>

namespace egohumanoid::dds {

struct BridgeConfig {
  // dds
  int domain_id = 1;                     // 0 on the real robot; 1 for the fake (tests)
  std::string network_interface = "lo";  // the NIC facing the robot (real) or loopback (fake)
  std::string mode = "arm_sdk";          // "arm_sdk" (rt/arm_sdk, upper body) or "lowcmd" (rt/lowcmd, whole body)
  // model
  std::string urdf = "models/g1/g1_29dof_dex3.urdf";
  // ramp
  double soft_start_s = 2.5;  // weight 0 -> 1 and targets measured -> commanded over this time
  double ramp_out_s = 2.5;    // weight 1 -> 0 over this time (>= 2 s)
  double rate_hz = 500.0;     // timer-driven publishing (ramp-out, damping) and the wall loop
  double status_rate_hz = 50.0;
  // guards
  double max_joint_vel_rad_s = 10.0;
  double max_tilt_rad = 1.0;
  double max_gyro_rad_s = 6.0;
  double max_winding_temp_c = 120.0;
  double max_casing_temp_c = 85.0;
  double state_timeout_ms = 1000.0;        // rt/lowstate lost
  std::string on_lost_state = "ramp_out";  // "ramp_out" (arm_sdk) or "damping" (lowcmd: kp 0, kd > 0)
  double damping_kd = 2.0;
  double command_timeout_ms = 200.0;  // controller silence (no joint command)
  double max_step_rad = 0.05;         // per published command, per joint
  double max_kp = 300.0;
  double max_kd = 10.0;
  // hands
  bool hands_enabled = true;
  bool hand_timeout_bit = true;
  std::array<int, 7> left_hand_motor_order{0, 1, 2, 3, 4, 5, 6};  // DDS motor i <- project hand joint order[i]
  std::array<int, 7> right_hand_motor_order{0, 1, 2, 3, 4, 5, 6};
  // locomotion
  bool loco_enabled = true;
  double loco_resend_period_ms = 100.0;  // SetVelocity re-sent this often (well within its duration)
  double loco_min_period_ms = 20.0;      // a changed velocity is sent at most this often
  double standing_height_m = 0.75;       // robot_state_t base_pos z when GetStandHeight gives none
  double loco_request_duration_s = 1.0;
  int loco_startup_fsm_id = 500;  // Start (walking); -1 = do not call SetFsmId at start-up
  bool loco_stand_height = true;  // send SetStandHeight when the commanded height changes
  double loco_max_vx_m_s = 0.3, loco_max_vy_m_s = 0.3, loco_max_yaw_rate_rad_s = 0.5;
  double loco_rpc_timeout_ms = 1000.0;  // a request without a response for this long is an error
};

// Throws std::runtime_error saying which key is wrong and how.
BridgeConfig load_bridge_config(const std::string& path);
void validate(const BridgeConfig& c);

}  // namespace egohumanoid::dds
