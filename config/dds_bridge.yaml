# build/bin/ego_dds_bridge: the controller's LCM commands <-> a Unitree G1's DDS interface.
# Every key is optional; unknown keys are rejected with the closest known one. Units in the names.
# Sources: shared/reference/unitree_g1/dds_interface.md (section numbers below). docs/real_g1.md
# says what to change for a real robot (domain 0, the NIC facing the robot).
dds:
  domain_id: 1                 # 1 = the DDS fake on loopback (tests); 0 on the real robot (§1, §8)
  network_interface: lo        # the ONLY interface used; the real robot's LAN NIC (192.168.123.0/24) on hardware
  mode: arm_sdk                # arm_sdk: waist + arms on rt/arm_sdk, Unitree's controller keeps the legs (§4).
                               # lowcmd: all 29 joints on rt/lowcmd; refused unless motion_switcher CheckMode
                               # says the built-in controller is released (debug mode) (§7)
model:
  urdf: models/g1/g1_29dof_dex3.urdf   # position and velocity limits on every command
ramp:
  soft_start_s: 2.5            # weight 0 -> 1, targets measured -> commanded (examples: 2-3 s, §4, §10)
  ramp_out_s: 2.5              # weight -> 0 (>= 2 s: sdk2 C++ example -0.2/s, xr_teleoperate 0.5/s, §4)
  rate_hz: 500.0               # timer-driven output (ramp-out, damping); commands go out at the controller's rate
  status_rate_hz: 50.0         # EGO_DDS_BRIDGE_STATUS
guards:
  max_joint_vel_rad_s: 10.0    # sdk2 terminations.hpp |dq| > 10 rad/s (§10)
  max_tilt_rad: 1.0            # sdk2 terminations.hpp tilt > 1 rad (§10)
  max_gyro_rad_s: 6.0          # sdk2 terminations.hpp gyro > 6 rad/s (§10)
  max_winding_temp_c: 120.0    # sdk2 terminations.hpp winding > 120 C (§10)
  max_casing_temp_c: 85.0      # sdk2 terminations.hpp casing > 85 C (§10)
  state_timeout_ms: 1000.0     # sdk2 terminations.hpp lowstate lost > 1 s (§10)
  on_lost_state: ramp_out      # arm_sdk: give the arms back to Unitree's controller; lowcmd: damping (§10)
  damping_kd: 2.0              # damping = kp 0, kd > 0 (§10)
  command_timeout_ms: 200.0    # controller silence (no EGO_JOINT_CMD) before ramping out (project's choice:
                               # 100 missed 500 Hz cycles; the controller itself holds after 90 ms without chunks)
  max_step_rad: 0.05           # per command and joint: 25 rad/s at 500 Hz (xr_teleoperate clips 20 -> 30 rad/s, §3)
  max_kp: 300.0                # highest kp in public code (xr_teleoperate holds joints at 300, §3)
  max_kd: 10.0
hands:
  enabled: true
  timeout_bit: true            # Dex3 mode byte bit 7 (GR00T 1, xr_teleoperate 0, §6)
  left_motor_order: [0, 1, 2, 3, 4, 5, 6]    # DDS motor i = project joint order[i]; Unitree's documentation:
  right_motor_order: [0, 1, 2, 3, 4, 5, 6]   # thumb 0-2, index 0-1, middle 0-1 (xr_teleoperate differs: unconfirmed, §6)
locomotion:
  enabled: true
  resend_period_ms: 100.0      # SetVelocity every 100 ms while active; each lasts request_duration_s (§7)
  min_period_ms: 20.0          # a changed velocity goes out at once, but at most every 20 ms (xr_teleoperate: 60 Hz)
  standing_height_m: 0.75      # robot_state_t base z when GetStandHeight answers nothing (the robot measures no height)
  request_duration_s: 1.0      # LocoClient Move uses 1 s (§7)
  startup_fsm_id: 500          # SetFsmId(500) = Start (walking) once the first state arrived; -1 = don't (§7)
  stand_height: true           # SetStandHeight when the commanded height changes (may do nothing on the robot, §7)
  max_vx_m_s: 0.3              # xr_teleoperate keeps speeds <= 0.3 (§7); robot limits unconfirmed
  max_vy_m_s: 0.3
  max_yaw_rate_rad_s: 0.5
  rpc_timeout_ms: 1000.0       # a request without a response for this long counts as an error
