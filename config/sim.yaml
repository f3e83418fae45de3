# The MuJoCo fake G1 (python/egohumanoid/sim). Units in key names. Loaded by egohumanoid/sim/config.py
# into frozen dataclasses that reject unknown keys. Override one value on the command line with
# `--set section.key=value` (e.g. --set camera.width=320).
model:
  robot_mjcf: models/g1/g1_29dof_dex3.xml   # the project's G1 (relative to the repo root)
  head_camera: head_camera                   # camera name in the MJCF
  left_ee_site: left_ee                      # end-effector sites (palm centre, spec end_effector_frame)
  right_ee_site: right_ee
physics:
  timestep_s: 0.002          # physics step; robot state is published every step (500 Hz)
  state_every_n_steps: 1     # publish robot state every N physics steps
pd:
  # Until the first valid joint command arrives the fake holds the standing pose with the model's
  # actuator gains (config/robot/g1.yaml); these group gains are the fallback for a model without
  # them. After that each EGO_JOINT_CMD carries its own gains; above max_* it is rejected.
  waist_kp: 200.0            # [N m / rad] (G1 waist motors: order of 100-300)
  waist_kd: 5.0              # [N m s / rad]
  arm_kp: 100.0              # shoulders, elbows
  arm_kd: 2.0
  wrist_kp: 40.0
  wrist_kd: 1.0
  hand_kp: 2.0               # Dex3 fingers
  hand_kd: 0.05
  max_kp: 1000.0             # reject commands with a gain above this
  max_kd: 100.0
  max_dq: 30.0               # reject a velocity feed-forward beyond this [rad/s] (G1 joints: under ~30 rad/s)
  torque_limit_scale: 1.0    # scale on the model's actuator force ranges (where present)
base:
  # The floating base stands in for the learned whole-body controller: it follows the commanded
  # velocity and height with a first-order lag, within limits.
  standing_height_m: 0.75    # pelvis height when standing (overridden by config/robot when it says)
  min_height_m: 0.45         # squat limit
  max_height_m: 0.80
  vx_max_m_s: 0.6
  vy_max_m_s: 0.4
  yaw_rate_max_rad_s: 1.0
  lag_s: 0.15                # first-order time constant for vx, vy, yaw rate
  height_lag_s: 0.25         # first-order time constant for the height
  accel_max_m_s2: 1.5        # limit on the lagged linear velocity's rate of change
  yaw_accel_max_rad_s2: 3.0
  height_rate_max_m_s: 0.3
  # Commands beyond these are rejected (out of range) instead of clamped:
  accept_speed_m_s: 3.0
  accept_yaw_rate_rad_s: 5.0
  accept_height_range_m: [0.2, 1.2]
gait:
  step_period_s: 0.8         # one full gait cycle (two steps)
  step_height_m: 0.06        # swing foot lift
  speed_threshold_m_s: 0.02  # below this (and yaw rate below yaw_threshold) the feet stand still
  yaw_threshold_rad_s: 0.05
  blend_s: 0.2               # time constant to fade the gait in and out
grasp:
  # Simplification of contact grasping: an object attaches to a hand when the hand's commanded
  # closure passes close_threshold with the object's centre within zone_radius_m of the palm
  # site, and detaches when the closure falls below open_threshold.
  zone_radius_m: 0.07
  close_threshold: 0.5       # closure in [0, 1]: mean over the curl joints of |q_cmd| / |limit|
  open_threshold: 0.25
  # Two-handed objects (scene metadata `two_handed`, e.g. the toy; sim/two_hand.py) attach only when
  # both hands are closed with the palms on opposite sides of the object's grip box, and follow the
  # palms' mid-pose. One hand alone does not lift them.
  two_hand_margin_m: 0.04      # each palm within the grip box grown by this (palms touch the sides; ~ palm half thickness)
  two_hand_face_depth_m: 0.04  # each palm at most this far inside the box from its own face (not both on one side)
  two_hand_release_m: 0.04     # detach when the palms move this much further apart than at the attach (the grip opens)
handle:
  # A handle bar (a scene's metadata "handle", e.g. the cart's) is held physically, not attached: a
  # closing hand (grasp.close_threshold) whose palm is within the bar's box grown by margin_m gets a
  # MuJoCo connect constraint to it, released below grasp.open_threshold (sim/handle.py).
  margin_m: 0.06             # the task detectors' handle_margin_m (config/tasks.yaml) is the same
camera:
  # the render size is the head camera's own (config/robot/g1.yaml camera.width_px / height_px)
  rate_hz: 20.0
  depth: false               # also publish EGO_CAMERA_DEPTH
  slices: 12                 # facets around rendered capsules (MuJoCo's default 28 renders 2x slower on CPU)
lockstep:
  # In lock-step the sim publishes EGO_SIM_CLOCK each step and waits for the controller's joint and
  # locomotion commands stamped >= the step's time (and, on policy frames, for the chunk computed
  # from that frame) before stepping. Waits re-publish the step's messages every retry_s.
  command_timeout_s: 2.0
  chunk_timeout_s: 2.0
  startup_timeout_s: 30.0    # the first step waits this long for the controller and the policy
  retry_s: 0.05
  policy_latency_steps: 0    # a chunk computed from frame k is due before the clock of step k + this
  start_time_us: 1000000     # simulated time of step 0 on the wire [us] (the controller rejects times <= 0)
realtime:
  clock: realtime            # wire timestamps in real-time mode [us]: realtime (CLOCK_REALTIME, the controller's wall clock) | monotonic
