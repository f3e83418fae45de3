# The C++ controller (build/bin/ego_controller). Units are in the key names.
# Every key is optional; unknown keys are rejected with the name of the closest known key.
model:
  urdf: models/g1/g1_29dof_dex3.urdf      # relative to the repository root (or absolute)

loop:
  rate_hz: 500.0                 # control rate
  realtime_priority: 80          # SCHED_FIFO priority to ask for (0 = don't); failure is reported, not fatal
  require_realtime: false        # true: refuse to run without SCHED_FIFO (for the real robot)
  receive_priority: 0            # SCHED_FIFO priority of the LCM receive threads, below the loop's (0 = don't);
                                 # reported, not fatal. Measured on the shared 2-core machine (load 9): 70 made
                                 # the chunk latency worse (p50 60 -> 140 us), so it is off by default
  lock_memory: false             # true: mlockall + prefault stack and heap (real robot: no page faults in the
                                 # loop); a refusal (ulimit -l, CAP_IPC_LOCK) is reported, not fatal
  status_rate_hz: 50.0           # controller status publish rate

timeouts:
  chunk_timeout_ms: 90.0         # RUNNING -> HOLD when no fresh chunk arrived for this long (a 20 Hz policy
                                 # may miss one chunk; HOLD comes within 100 ms of the last one)
  state_timeout_ms: 50.0         # robot state older than this is stale: forces HOLD
  auto_start: true               # IDLE -> RUNNING on the first valid chunk (else wait for operator START)
  max_clock_jump_ms: 50.0        # lock-step: a sim clock tick further ahead is rejected (counted) unless the
                                 # next ticks confirm the new time base (3 in a row)

chunk:                           # the chunk length is chunk_length in config/action_space.yaml
  max_overlap: 10                # upper bound of the blended overlap m [steps]: the paper gives none; the
                                 # whole remainder (~45 steps) would make a new chunk take over only after ~1 s
  max_age_ms: 1000.0             # reject chunks computed from observations older than this
  max_future_ms: 50.0            # reject chunks stamped further than this in the future (clock skew)
  max_wrist_translation_m: 0.05  # per-step wrist delta bound (|dx,dy,dz|); 1 m/s at 20 Hz
  max_wrist_rotation_rad: 0.35   # per-step wrist rotation bound (|rx,ry,rz|); 7 rad/s at 20 Hz
  max_delta_height_m: 0.03       # per-step height change bound

locomotion:
  vx_forward_m_s: 0.2            # bin +1 of vx
  vx_backward_m_s: 0.1           # bin -1 of vx (magnitude)
  vy_m_s: 0.2                    # bins +-1 of vy
  yaw_rad_s: 0.3                 # bins +-1 of yaw (counter-clockwise positive)
  max_accel_m_s2: 1.0            # jerk-limited velocity commands: acceleration bound
  max_jerk_m_s3: 5.0             #   and jerk bound (linear); angular uses the same numbers in rad
  base_height_m: 0.75            # nominal standing pelvis height
  min_base_height_m: 0.45        # squat limit
  max_base_height_m: 0.80

workspace:                        # wrist target clamp, base (pelvis) frame [m]
  left_min_m:  [-0.10, -0.10, -0.45]
  left_max_m:  [ 0.65,  0.75,  0.45]
  right_min_m: [-0.10, -0.75, -0.45]
  right_max_m: [ 0.65,  0.10,  0.45]

limits:                           # joint-space smoothing (ruckig) for arms and hands
  arm_max_vel_rad_s: 3.0          # below the G1 motor limits; also capped by the URDF's limits
  arm_max_acc_rad_s2: 20.0
  arm_max_jerk_rad_s3: 400.0
  hand_max_vel_rad_s: 5.0
  hand_max_acc_rad_s2: 50.0
  hand_max_jerk_rad_s3: 1000.0
  position_margin_rad: 0.01       # targets are kept this far inside the URDF position limits

gains:                            # PD gains sent with the joint command
  waist_kp: 200.0
  waist_kd: 5.0
  arm_kp: 80.0
  arm_kd: 3.0
  hand_kp: 5.0
  hand_kd: 0.2
  estop_kd: 3.0                   # ESTOP: kp = 0, this damping only

ik:
  position_weight: 1.0            # weighted pose error: [1/m]
  orientation_weight: 0.5         #   and [1/rad]
  max_iterations: 150             # per solve (warm start at 20 Hz converges in a few); bounds the cycle
  max_attempts: 1                 # warm start only: restarts could jump to another IK branch (a joint-space
                                  # leap the arm would really make); unreachable -> closest on this branch
  anti_windup: true               # unreachable target: re-anchor that wrist's target at the reached pose,
                                  # so later deltas move from where the hand really is,
  windup_position_m: 0.005        #   when the closest solution misses by more than this
  windup_rotation_rad: 0.05       #   or this
