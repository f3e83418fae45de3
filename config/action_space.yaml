# The unified action space: the one source of truth for its layout and conventions.
# Read by python/egohumanoid/spec.py; generated into cpp/include/egohumanoid/generated/action_spec.hpp
# by `egohumanoid model generate` (--check: is it up to date?); C++ and Python are checked against each
# other across the C ABI by tests/python/test_spec.py.
version: 1
rate_hz: 20.0              # action rate [Hz]; step period 0.05 s
chunk_length: 50           # actions per chunk
dim: 18
dtype: float32
# slices are [start, stop)
fields:
  left_wrist_delta:  {start: 0,  stop: 6,  names: [dx, dy, dz, rx, ry, rz], kind: continuous}
  right_wrist_delta: {start: 6,  stop: 12, names: [dx, dy, dz, rx, ry, rz], kind: continuous}
  locomotion:        {start: 12, stop: 15, names: [vx, vy, yaw], kind: discrete, values: [-1, 0, 1]}
  gripper:           {start: 15, stop: 17, names: [left, right], kind: discrete, values: [0, 1]}  # 0 open, 1 closed
  delta_height:      {start: 17, stop: 18, names: [dz], kind: continuous}                        # [m]
# Frames
# Base frame B, the one frame of wrist poses and deltas for human data, robot data and the
# controller: origin at the pelvis, z up (against gravity), x the facing direction, y left. On the
# robot the facing direction is the heading of the pelvis link's x axis, so B differs from the
# pelvis link frame P by the pelvis's roll and pitch only: B_R_P = Rz(yaw)^T W_R_P with
# yaw = atan2(W_R_P[1,0], W_R_P[0,0]) (W: world, z up; W_R_P from robot_state_t.base_quat). FK and
# IK run in P (the KDL chains start at the pelvis link); the controller converts its targets with
# the measured pelvis orientation (cpp/include/egohumanoid/base_frame.hpp), the robot-log aligner
# its FK poses (python/egohumanoid/align/frames.py base_R_pelvis); tests/python/native/test_base_frame.py
# checks both with a pitching pelvis. Human recordings: heading from the hip line, z up.
base_frame: "origin at the pelvis; z up (against gravity); x the facing direction; y left"
end_effector_frame: "palm centre; x toward the fingers; z out of the back of the hand; y = z cross x"
# Delta convention: with T_t a wrist pose in the base frame, D_t = inverse(T_t) * T_(t+1);
# translation expressed in the wrist frame at t [m], rotation as a rotation vector (SO(3) log) [rad].
# Execution: T_(t+1) = T_t * D_t.
quaternion_order: wxyz     # everywhere inside the project (MuJoCo order); the human HDF5 input is xyzw
# Locomotion bins -> velocity commands (defaults; the controller config may override)
locomotion_velocity:
  vx_forward_m_s: 0.2
  vx_backward_m_s: 0.1
  vy_m_s: 0.2
  yaw_rad_s: 0.3
