# Action alignment: human recordings (official HDF5) and robot LCM logs -> the 18-D action space.
# Read by python/egohumanoid/align/config.py (frozen dataclasses; unknown keys are rejected).
# Parameters from the paper's appendix unless marked "ours".
resample:
  rate_hz: 100.0             # uniform grid the raw streams are interpolated onto [Hz]
  downsample: 5              # 100 Hz -> 20 Hz (the action rate of config/action_space.yaml)
  max_gap_s: 0.5             # ours: a gap in the recording longer than this flags the frames in it [s]
upper_body:
  sg_window: 11              # Savitzky-Golay window on wrist translations and SO(3) tangent [samples at 100 Hz]
  sg_order: 3                # polynomial order
  max_interp_gap_s: 1.0      # ours: hand-tracking gaps up to this are bridged by interpolation in the base frame,
                             # longer ones hold the last pose (both flagged) [s]
  hand_frame: rigid_fit      # ours: rigid_fit (the episode's palm template, fitted by least squares to the 10
                             # palm-rigid joints of each sample) | joints (wrist, middle/index/little knuckles only)
locomotion:
  sg_window: 11              # Savitzky-Golay window on the pelvis trajectory and heading [samples]
  sg_order: 3
  heading: facing            # facing (base frame x from the hip line, ours) | path_tangent (paper / official release)
  heading_sg_window: 31      # ours: Savitzky-Golay on the facing heading, the base frame's yaw [samples]. Two hip
  heading_sg_order: 5        # joints 18 cm apart make it the noisiest input of the wrist poses in the base frame;
                             # (31, 5) has 0.74x the noise of (11, 3) and passes gait sway up to 2.5 Hz (>= 99.5%)
  base_lowpass_hz: 4.0       # ours: zero-phase low-pass on the pelvis position and heading after the SG, above
                             # their true motion (gait bob near 2 Hz, sway near 1 Hz): body-tracking jitter of 3-8 mm per
                             # joint otherwise puts >1 cm rms on the wrists through the base frame; 0 disables [Hz]
  gait_lowpass_hz: 0.5       # ours: zero-phase low-pass on vy and yaw rate, within each piece of motion on its own
                             # (stands and walks are not averaged together): removes gait sway (pelvis yaw +-5 deg
                             # and lateral sway at the stride frequency, 0.5-2 Hz; at 0.6 Hz a slow stride's lateral
                             # sway still crossed the vy threshold); 0 disables [Hz]
  motion_lowpass_hz: 2.0     # ours: light low-pass that finds where the body moves (any axis over its threshold)
                             # and gives vx (forward speed does not swing through zero with the gait) [Hz]
  motion_off_fraction: 0.5   # ours: motion and the forward state end below this fraction of the bin threshold
  min_stand_s: 0.25          # ours: pauses in motion shorter than this are closed (a slow turn's sway dips) [s]
  min_motion_s: 0.2          # ours: bursts of motion shorter than this are dropped (tracker glitches) [s]
  path_tangent_min_speed_m_s: 0.05  # path_tangent only: below this speed the heading is held [m/s]
  vx_threshold_m_s: 0.04     # |mean vx| above this -> bin +-1
  vy_threshold_m_s: 0.04
  yaw_threshold_rad_s: 0.2
  discretisation: displacement  # ours: displacement | threshold (the paper's rule: bin = sign where |v| > threshold).
                             # A bin moves the robot at a fixed speed (action_space.yaml locomotion_velocity), so a
                             # thresholded low-pass made a 0.2-0.3 m side step 0.45 m of lateral bins (any speed over
                             # 0.04 m/s became 0.2 m/s, the 0.5 Hz filter spread it over the stand that followed).
                             # displacement: the thresholded runs say where and which way; each run then lasts as many
                             # steps as the human's displacement along its axis needs at the bins' speed, at its centroid
  bin_margin_s: 0.5          # ours: a run's displacement is measured over it and up to this far on each side [s]
  max_stretch: 1.0           # ours: a run lasts at most this times the human's motion (vx: its thresholded run; vy and
                             # yaw: also where the pace is at least half its peak): a human faster than the bins is
                             # followed in time, not in distance; above 1, frames that show the human arrived would
                             # be labelled "walk on" (a policy trained on them overshoots)
  pace_window_s: 1.0         # ours: the human's pace = its body-frame velocity averaged over about a stride [s]
  core_speed_fraction: 0.5   # ours (vx, vy): where the pace reaches this fraction of the bin's speed, the bin stays on
                             # (a walk at 0.6x the bins' speed keeps its labels: they say which way the human moves
                             # while it moves); at 0.5 a human at the bins' pace gets the steps its displacement needs
                             # (half-speed crossings). Not on yaw: heading sway leaks through the stride average
  min_turn_rad: 0.06         # ours: turns in place too short for the 0.5 Hz yaw low-pass are found on the light
                             # low-pass of the yaw rate (while the body does not translate) when they turn at least
                             # this; the heading's tracking noise wanders by up to ~0.05 rad at a recording's ends [rad]
  # delta_height: the paper thresholds inter-frame pelvis height changes (a stand/squat primitive). The gait's
  # 1-2.5 cm bob near 2 Hz is as large per step as a slow squat, so where the height moves is found on a
  # low-pass below the step frequency; a step's command is its height change there, 0 elsewhere (ours)
  height_lowpass_hz: 0.6     # ours: zero-phase low-pass that finds squats and stand-ups; 0: plain differences [Hz]
  height_rate_m_s: 0.02      # ours: the height moves above this low-passed rate (stops below motion_off_fraction of it)
  height_smooth_hz: 1.5      # ours: inside those runs a step's command is its change of the height low-passed at this
                             # (a walk that starts as the stand-up ends adds less of its bob: 0.3-0.6 cm against 1 cm) [Hz]
gripper:
  lowpass_hz: 6.0            # zero-phase Butterworth low-pass on the 26 hand joint positions [Hz]
  sg_window: 11              # then Savitzky-Golay [samples]
  sg_order: 3
  fingers: [thumb, index, middle, ring, little]   # fingers averaged into the hand's bend
  # Bend = curvature at the midpoint of a quadratic fitted to the finger polyline, times the polyline
  # length (dimensionless, about the finger's total bend angle [rad]; hand-size independent).
  # Bend of a finger whose joints all flex by a: ~0.5 at 7 deg, 1.4 at 20 deg (a relaxed real hand),
  # 2.15 at 29 deg, 2.75 at 34 deg, 5 at 50 deg (closed on an object). The thresholds sit between a
  # relaxed hand and a grasp (~31 / ~27 deg per joint); at 1.25 / 0.95 a relaxed hand read as closed.
  close_above: 2.4           # hysteresis: open -> closed when the mean bend rises above this
  open_below: 1.9            # closed -> open when it falls below this
robot:
  base_frame: gravity_aligned   # gravity_aligned = the action space's base frame (pelvis position, pelvis heading, z up;
                                # what the controller executes) | pelvis_link (diagnostics only: differs when the pelvis tilts)
  gripper_source: state      # state (hand joint flexion) | command (commanded hand targets)
  flexion_joints: [3, 4, 5, 6]            # Dex3 SDK indices of index_0, index_1, middle_0, middle_1
  flexion_full_rad: [1.5708, 1.74533, 1.5708, 1.74533]  # |q| of those joints fully closed [rad]
  left_flexion_sign: -1.0    # left hand closes toward negative angles, right toward positive (dex3_hand.md)
  right_flexion_sign: 1.0
  close_above: 0.5           # hysteresis on the mean flexion fraction
  open_below: 0.35
  loco_source: executed      # executed: the bins the controller executed at each step, recovered from the logged
                             # action chunks through the controller's own blender (C++ ChunkBlender, its rules from
                             # controller_config): what the robot's discrete locomotion interface was told, so a
                             # replay walks the same path (the executed velocity is jerk-limited: thresholding it
                             # delayed each bin ~0.4 s and turned a walk's on/off corrections near its goal into
                             # full-speed runs, up to 50 % more steps) | command: bin the logged smoothed velocity
                             # command with the thresholds below (logs without action chunks)
  controller_config: config/controller.yaml   # the recorded controller's config (its chunk rules); repo-relative or absolute
  loco_threshold_scale: 1.0  # command source: velocities are binned with the locomotion thresholds times this
