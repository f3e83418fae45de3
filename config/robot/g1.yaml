# The project's Unitree G1 29-DoF + Dex3-1 (7 joints per hand) model: the ONE source of truth.
# `egohumanoid model generate` writes models/g1/g1_29dof_dex3.xml (MJCF), models/g1/g1_29dof_dex3.urdf
# and models/g1/scene.xml from this file; tests/python/model/test_model.py checks the committed files are
# exactly what this file generates.
#
# Sources (facts, not copies): body offsets, joint axes and ranges, effort limits and inertials of the
# 29 body joints from Unitree's public MuJoCo model g1_29dof.xml (BSD-3-Clause); Dex3-1 hand offsets,
# axes, ranges, masses and torque limits from the Menagerie g1_with_hands model (see
# shared/reference/dex3_hand.md). Geometry is ours: primitive capsules/cylinders/boxes/spheres sized
# to the links' mesh bounding boxes (no meshes, for fast software rendering).
#
# Units: metres, radians, kg, kg m^2, N m, rad/s. Quaternions are w, x, y, z.
#
# Frames
# - Base = pelvis frame: x forward, y left, z up. Checked on the reference: the left hip is at +y
#   (0.064452), the legs hang along -z, and the feet extend towards +x (toes; foot mesh x from
#   -0.066 to +0.142). The action spec's base frame is this pelvis frame.
# - Every body frame, joint axis and range is the reference's, so a joint angle means on this model
#   what it means on the robot and in the SDK.
# - In the zero pose the arms hang, the elbows are bent 90 deg and each forearm points forward (+x);
#   the wrist_yaw_link frame then has x along the forearm towards the fingers.
#
# Which side of the hand is the palm (needed for the end-effector frame, z out of the BACK):
#   In left_wrist_yaw_link, the thumb chain leaves the hand towards -y (thumb_1 at y -0.0193 from
#   thumb_0, thumb_2 another -0.0458), and index/middle extend along +x and rotate about +z with
#   range [-1.5708, 0]: a negative rotation about +z takes a fingertip at +x towards -y. The fingers
#   close towards -y and the thumb sits on -y: the palm faces -y (in the zero arm pose, towards the
#   body's midline, as a human palm in a hand-shake), so the BACK of the left hand is +y.
#   The right hand is mirrored (finger ranges [0, 1.5708], thumb towards +y): palm +y, back -y.
# End-effector frames (MJCF sites left_ee/right_ee, URDF fixed links left_ee_link/right_ee_link,
# parent *_wrist_yaw_link), at the palm centre (centre of the Dex3 palm box, x 0.0415 + 0.1102/2):
#   x toward the fingers = +x of wrist_yaw_link for both hands;
#   left:  z = +y_wrist (back of hand), y = z cross x = -z_wrist  -> quat = Rx(-90 deg)
#   right: z = -y_wrist (back of hand), y = z cross x = +z_wrist  -> quat = Rx(+90 deg)
#
# Head camera (ZED X Mini on the head, the paper's only camera): MJCF camera `head_camera` in
# torso_link, URDF fixed link `head_camera_link` (child of torso_link) in the OpenCV optical
# convention (x right, y down, z forward = the viewing direction). MuJoCo cameras look along their
# -z with y up and x right, so R_torso_cv = R_torso_mujococam * diag(1, -1, -1) (flip y and z).
# Intrinsics of a W x H render: fx = fy = (H/2) / tan(fovy/2), cx = (W-1)/2, cy = (H-1)/2 with pixel
# centres at integer coordinates (MuJoCo's fovy is vertical, pixels are square; egohumanoid/model/camera.py).
#
# Joint order everywhere outside MuJoCo's qpos = Unitree SDK order (sdk_joint_order below): the 29
# body joints of LowCmd/LowState, then the left hand's 7 and the right hand's 7 in the Dex3 order
# thumb_0, thumb_1, thumb_2, index_0, index_1, middle_0, middle_1. MuJoCo's qpos follows the body
# tree (the left hand's joints come right after the left wrist); the MJCF actuators are in SDK order.

name: g1_29dof_dex3

# Motor groups: limits, default PD gains (used by the fake robot's position actuators), and the
# joint's passive dynamics. effort_n_m = Unitree's actuatorfrcrange (body) / Dex3 torque limits;
# velocity_rad_s = the joint velocity limits of Unitree's G1 URDF (hip and waist-yaw motors 32 rad/s,
# knee 20 rad/s, ankle and waist roll/pitch 37 rad/s, shoulder/elbow/wrist-roll 37 rad/s, 5 N m
# wrist pitch/yaw motors 22 rad/s; these are not in shared/reference, they are recalled from that
# URDF: check against Unitree's documentation before trusting the last digit); Dex3 joints
# ~ 3.14 rad/s (order of magnitude: the hand's servos close fully in about half a second). kp [N m/rad] / kd [N m s/rad] are of the order Unitree
# uses on the G1 (legs 100-150 / 2-5, ankles 40 / 2, arms 40-80 / 1.5-3, Dex3 1.5 / 0.2).
# armature [kg m^2], damping [N m s/rad], frictionloss [N m] as in the reference MJCF (body joints).
motors:
  hip:          {effort_n_m: 88.0,  velocity_rad_s: 32.0, kp: 100.0, kd: 2.5, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  knee:         {effort_n_m: 139.0, velocity_rad_s: 20.0, kp: 150.0, kd: 5.0, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  ankle:        {effort_n_m: 50.0,  velocity_rad_s: 37.0, kp: 40.0,  kd: 2.0, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  waist_yaw:    {effort_n_m: 88.0,  velocity_rad_s: 32.0, kp: 200.0, kd: 5.0, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  waist:        {effort_n_m: 50.0,  velocity_rad_s: 37.0, kp: 200.0, kd: 5.0, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  arm:          {effort_n_m: 25.0,  velocity_rad_s: 37.0, kp: 80.0,  kd: 3.0, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  wrist_roll:   {effort_n_m: 25.0,  velocity_rad_s: 37.0, kp: 40.0,  kd: 1.5, armature: 0.01,  damping: 0.05, frictionloss: 0.2}
  wrist:        {effort_n_m: 5.0,   velocity_rad_s: 22.0, kp: 40.0,  kd: 1.5, armature: 0.01,  damping: 0.05, frictionloss: 0.1}
  hand_thumb_0: {effort_n_m: 2.45,  velocity_rad_s: 3.14, kp: 1.5,   kd: 0.2, armature: 0.001, damping: 0.01, frictionloss: 0.01}
  hand:         {effort_n_m: 1.4,   velocity_rad_s: 3.14, kp: 1.5,   kd: 0.2, armature: 0.001, damping: 0.01, frictionloss: 0.01}

sdk_joint_order:
  # 0-11 legs
  - left_hip_pitch_joint
  - left_hip_roll_joint
  - left_hip_yaw_joint
  - left_knee_joint
  - left_ankle_pitch_joint
  - left_ankle_roll_joint
  - right_hip_pitch_joint
  - right_hip_roll_joint
  - right_hip_yaw_joint
  - right_knee_joint
  - right_ankle_pitch_joint
  - right_ankle_roll_joint
  # 12-14 waist
  - waist_yaw_joint
  - waist_roll_joint
  - waist_pitch_joint
  # 15-21 left arm
  - left_shoulder_pitch_joint
  - left_shoulder_roll_joint
  - left_shoulder_yaw_joint
  - left_elbow_joint
  - left_wrist_roll_joint
  - left_wrist_pitch_joint
  - left_wrist_yaw_joint
  # 22-28 right arm
  - right_shoulder_pitch_joint
  - right_shoulder_roll_joint
  - right_shoulder_yaw_joint
  - right_elbow_joint
  - right_wrist_roll_joint
  - right_wrist_pitch_joint
  - right_wrist_yaw_joint
  # 29-35 left Dex3, 36-42 right Dex3 (HandCmd order)
  - left_hand_thumb_0_joint
  - left_hand_thumb_1_joint
  - left_hand_thumb_2_joint
  - left_hand_index_0_joint
  - left_hand_index_1_joint
  - left_hand_middle_0_joint
  - left_hand_middle_1_joint
  - right_hand_thumb_0_joint
  - right_hand_thumb_1_joint
  - right_hand_thumb_2_joint
  - right_hand_index_0_joint
  - right_hand_index_1_joint
  - right_hand_middle_0_joint
  - right_hand_middle_1_joint

# Joint groups, [start, stop) in sdk_joint_order (checked: contiguous, in this order, these sizes).
# The C++ joint tables (cpp/include/egohumanoid/generated/g1_tables.hpp) and every Python index
# range come from these.
joint_groups:
  legs: [0, 12]
  waist: [12, 15]
  left_arm: [15, 22]
  right_arm: [22, 29]
  left_hand: [29, 36]
  right_hand: [36, 43]

# Dex3 postures [rad] the controller commands for gripper 0 (open) and 1 (closed); joints not
# listed are 0. Closed: fingers curled well inside the joint ranges below (left index/middle in
# [-1.5708, 0] / [-1.74533, 0], thumb_2 in [0, 1.74533]); the right hand mirrors the left (joints
# about z flip sign, thumb_0 about y keeps it). Generated into the C++ tables (IntegratorConfig).
hand_postures:
  open: {}
  closed:
    left_hand_thumb_1_joint: 0.6
    left_hand_thumb_2_joint: 1.0
    left_hand_index_0_joint: -1.1
    left_hand_index_1_joint: -1.2
    left_hand_middle_0_joint: -1.1
    left_hand_middle_1_joint: -1.2
    right_hand_thumb_1_joint: -0.6
    right_hand_thumb_2_joint: -1.0
    right_hand_index_0_joint: 1.1
    right_hand_index_1_joint: 1.2
    right_hand_middle_0_joint: 1.1
    right_hand_middle_1_joint: 1.2

# Default standing pose [rad] (joints not listed are 0): knees slightly bent as in Unitree's
# locomotion defaults; arms manipulation-ready: upper arms hanging, slightly abducted, forearms
# forward and ~17 deg down, palms facing each other, both ee frames in the head camera's view
# (about 25 deg below its optical axis); Dex3 open (all 0). The generator computes the pelvis
# height at which the feet's contact points touch the floor (MJCF keyframe `stand`).
default_pose:
  left_hip_pitch_joint: -0.1
  left_knee_joint: 0.3
  left_ankle_pitch_joint: -0.2
  right_hip_pitch_joint: -0.1
  right_knee_joint: 0.3
  right_ankle_pitch_joint: -0.2
  left_shoulder_roll_joint: 0.1
  left_elbow_joint: 0.3
  right_shoulder_roll_joint: -0.1
  right_elbow_joint: 0.3

# Fixed frames (MJCF sites; URDF fixed links named <name>_link).
frames:
  left_ee:  {parent: left_wrist_yaw_link,  pos: [0.0966, 0.003, 0],  quat: [0.7071067811865476, -0.7071067811865476, 0, 0]}
  right_ee: {parent: right_wrist_yaw_link, pos: [0.0966, -0.003, 0], quat: [0.7071067811865476, 0.7071067811865476, 0, 0]}
  imu:      {parent: pelvis, pos: [0, 0, 0], quat: [1, 0, 0, 0]}

# Head camera in torso_link: on the front of the head (head capsule front at x 0.076), looking
# forward and pitched down; ~1.2 m above the floor in the default pose (checked by the tests).
camera:
  name: head_camera
  parent: torso_link
  pos: [0.08, 0, 0.4]
  pitch_down_deg: 40.0
  fovy_deg: 70.0
  width_px: 224           # render size of the head camera [px]: the sim renders it, the policy client expects it
  height_px: 224

# Contacts: geoms with role `collision` (every link's primitive except the feet's display boxes;
# the feet touch the ground through the four sole contact points of Unitree's model) collide with
# the world (contype 2, conaffinity 1: floor and objects have MuJoCo's default contype 1), and
# robot geoms never collide with each other (2 & 1 = 0), so overlapping primitives at the joints
# cannot produce self-contact explosions. Hands (palm, fingers) get condim 4 (torsional friction)
# for grasping.
contact:
  hand_condim: 4
  hand_friction: [1.0, 0.02, 0.0001]
  foot_friction: [1.0, 0.005, 0.0001]

# Bodies in tree order (parent before child). pos/quat: the body frame in its parent [m, w x y z].
# joint: the hinge that moves the body (axis in the body frame), range [rad], motor group above.
# inertial: mass [kg], centre of mass pos, principal axes quat, diaginertia [kg m^2]; hand links'
# inertials are ours (solid box/cylinder of the link's primitive with the Dex3 mass), the palm's
# mass is in the reference's wrist_yaw_link inertial. geoms: role visual (drawn, no contacts) or
# collision (drawn and colliding), color dark/light; capsules/cylinders by fromto + radius, boxes by
# centre + half sizes, spheres by centre + radius.
bodies:
  pelvis:
    parent: null
    inertial: {mass: 3.813, pos: [0, 0, -0.07605], quat: [1, 0, -0.000399148, 0], diaginertia: [0.010549, 0.0093089, 0.0079184]}
    geoms:
      - {type: box, pos: [0, 0, -0.07], half_size: [0.045, 0.065, 0.07], role: collision, color: dark}
  left_hip_pitch_link:
    parent: pelvis
    pos: [0, 0.064452, -0.1027]
    joint: {name: left_hip_pitch_joint, axis: [0, 1, 0], range: [-2.5307, 2.8798], motor: hip}
    inertial: {mass: 1.35, pos: [0.002741, 0.047791, -0.02606], quat: [0.954862, 0.293964, 0.0302556, 0.030122], diaginertia: [0.00181517, 0.00153422, 0.00116212]}
    geoms:
      - {type: cylinder, fromto: [0, 0.015, 0, 0, 0.085, 0], radius: 0.04, role: collision, color: dark}
  left_hip_roll_link:
    parent: left_hip_pitch_link
    pos: [0, 0.052, -0.030465]
    quat: [0.996179, 0, -0.0873386, 0]
    joint: {name: left_hip_roll_joint, axis: [1, 0, 0], range: [-0.5236, 2.9671], motor: hip}
    inertial: {mass: 1.52, pos: [0.029812, -0.001045, -0.087934], quat: [0.977808, -1.97119e-05, 0.205576, -0.0403793], diaginertia: [0.00254986, 0.00241169, 0.00148755]}
    geoms:
      - {type: capsule, fromto: [0.025, 0, -0.01, 0.025, 0, -0.115], radius: 0.04, role: collision, color: light}
  left_hip_yaw_link:
    parent: left_hip_roll_link
    pos: [0.025001, 0, -0.12412]
    joint: {name: left_hip_yaw_joint, axis: [0, 0, 1], range: [-2.7576, 2.7576], motor: hip}
    inertial: {mass: 1.702, pos: [-0.057709, -0.010981, -0.15078], quat: [0.600598, 0.15832, 0.223482, 0.751181], diaginertia: [0.00776166, 0.00717575, 0.00160139]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.03, -0.078273, 0.0021489, -0.17734], radius: 0.05, role: collision, color: light}
  left_knee_link:
    parent: left_hip_yaw_link
    pos: [-0.078273, 0.0021489, -0.17734]
    quat: [0.996179, 0, 0.0873386, 0]
    joint: {name: left_knee_joint, axis: [0, 1, 0], range: [-0.087267, 2.8798], motor: knee}
    inertial: {mass: 1.932, pos: [0.005457, 0.003964, -0.12074], quat: [0.923418, -0.0327699, 0.0158246, 0.382067], diaginertia: [0.0113804, 0.0112778, 0.00146458]}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0, 0, -0.28], radius: 0.038, role: collision, color: light}
  left_ankle_pitch_link:
    parent: left_knee_link
    pos: [0, -9.4445e-05, -0.30001]
    joint: {name: left_ankle_pitch_joint, axis: [0, 1, 0], range: [-0.87267, 0.5236], motor: ankle}
    inertial: {mass: 0.074, pos: [-0.007269, 0, 0.011137], quat: [0.603053, 0.369225, 0.369225, 0.603053], diaginertia: [1.89e-05, 1.40805e-05, 6.9195e-06]}
    geoms:
      - {type: sphere, pos: [0, 0, 0], radius: 0.022, role: collision, color: light}
  left_ankle_roll_link:
    parent: left_ankle_pitch_link
    pos: [0, 0, -0.017558]
    joint: {name: left_ankle_roll_joint, axis: [1, 0, 0], range: [-0.2618, 0.2618], motor: ankle}
    inertial: {mass: 0.608, pos: [0.026505, 0, -0.016425], quat: [-0.000481092, 0.728482, -0.000618967, 0.685065], diaginertia: [0.00167218, 0.0016161, 0.000217621]}
    geoms:
      - {type: box, pos: [0.0383, 0, -0.0175], half_size: [0.104, 0.036, 0.0175], role: visual, color: dark}
      - {type: sphere, pos: [-0.05, 0.025, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [-0.05, -0.025, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [0.12, 0.03, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [0.12, -0.03, -0.03], radius: 0.005, role: collision, color: dark}
  right_hip_pitch_link:
    parent: pelvis
    pos: [0, -0.064452, -0.1027]
    joint: {name: right_hip_pitch_joint, axis: [0, 1, 0], range: [-2.5307, 2.8798], motor: hip}
    inertial: {mass: 1.35, pos: [0.002741, -0.047791, -0.02606], quat: [0.954862, -0.293964, 0.0302556, -0.030122], diaginertia: [0.00181517, 0.00153422, 0.00116212]}
    geoms:
      - {type: cylinder, fromto: [0, -0.015, 0, 0, -0.085, 0], radius: 0.04, role: collision, color: dark}
  right_hip_roll_link:
    parent: right_hip_pitch_link
    pos: [0, -0.052, -0.030465]
    quat: [0.996179, 0, -0.0873386, 0]
    joint: {name: right_hip_roll_joint, axis: [1, 0, 0], range: [-2.9671, 0.5236], motor: hip}
    inertial: {mass: 1.52, pos: [0.029812, 0.001045, -0.087934], quat: [0.977808, 1.97119e-05, 0.205576, 0.0403793], diaginertia: [0.00254986, 0.00241169, 0.00148755]}
    geoms:
      - {type: capsule, fromto: [0.025, 0, -0.01, 0.025, 0, -0.115], radius: 0.04, role: collision, color: light}
  right_hip_yaw_link:
    parent: right_hip_roll_link
    pos: [0.025001, 0, -0.12412]
    joint: {name: right_hip_yaw_joint, axis: [0, 0, 1], range: [-2.7576, 2.7576], motor: hip}
    inertial: {mass: 1.702, pos: [-0.057709, 0.010981, -0.15078], quat: [0.751181, 0.223482, 0.15832, 0.600598], diaginertia: [0.00776166, 0.00717575, 0.00160139]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.03, -0.078273, -0.0021489, -0.17734], radius: 0.05, role: collision, color: light}
  right_knee_link:
    parent: right_hip_yaw_link
    pos: [-0.078273, -0.0021489, -0.17734]
    quat: [0.996179, 0, 0.0873386, 0]
    joint: {name: right_knee_joint, axis: [0, 1, 0], range: [-0.087267, 2.8798], motor: knee}
    inertial: {mass: 1.932, pos: [0.005457, -0.003964, -0.12074], quat: [0.923439, 0.0345276, 0.0116333, -0.382012], diaginertia: [0.011374, 0.0112843, 0.00146452]}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0, 0, -0.28], radius: 0.038, role: collision, color: light}
  right_ankle_pitch_link:
    parent: right_knee_link
    pos: [0, 9.4445e-05, -0.30001]
    joint: {name: right_ankle_pitch_joint, axis: [0, 1, 0], range: [-0.87267, 0.5236], motor: ankle}
    inertial: {mass: 0.074, pos: [-0.007269, 0, 0.011137], quat: [0.603053, 0.369225, 0.369225, 0.603053], diaginertia: [1.89e-05, 1.40805e-05, 6.9195e-06]}
    geoms:
      - {type: sphere, pos: [0, 0, 0], radius: 0.022, role: collision, color: light}
  right_ankle_roll_link:
    parent: right_ankle_pitch_link
    pos: [0, 0, -0.017558]
    joint: {name: right_ankle_roll_joint, axis: [1, 0, 0], range: [-0.2618, 0.2618], motor: ankle}
    inertial: {mass: 0.608, pos: [0.026505, 0, -0.016425], quat: [0.000481092, 0.728482, 0.000618967, 0.685065], diaginertia: [0.00167218, 0.0016161, 0.000217621]}
    geoms:
      - {type: box, pos: [0.0383, 0, -0.0175], half_size: [0.104, 0.036, 0.0175], role: visual, color: dark}
      - {type: sphere, pos: [-0.05, -0.025, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [-0.05, 0.025, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [0.12, -0.03, -0.03], radius: 0.005, role: collision, color: dark}
      - {type: sphere, pos: [0.12, 0.03, -0.03], radius: 0.005, role: collision, color: dark}
  waist_yaw_link:
    parent: pelvis
    pos: [0, 0, 0]
    joint: {name: waist_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618], motor: waist_yaw}
    inertial: {mass: 0.244, pos: [0.003964, 0, 0.018769], quat: [-0.0178291, 0.628464, 0.0282471, 0.777121], diaginertia: [0.000158561, 0.000124229, 9.67669e-05]}
    geoms:
      - {type: cylinder, fromto: [0, 0, 0.002, 0, 0, 0.046], radius: 0.042, role: collision, color: light}
  waist_roll_link:
    parent: waist_yaw_link
    pos: [-0.0039635, 0, 0.035]
    joint: {name: waist_roll_joint, axis: [1, 0, 0], range: [-0.52, 0.52], motor: waist}
    inertial: {mass: 0.047, pos: [0, -0.000236, 0.010111], quat: [0.99979, 0.020492, 0, 0], diaginertia: [7.515e-06, 6.40206e-06, 3.98394e-06]}
    geoms:
      - {type: box, pos: [0, 0, 0.01], half_size: [0.02, 0.03, 0.012], role: collision, color: light}
  torso_link:
    parent: waist_roll_link
    pos: [0, 0, 0.019]
    joint: {name: waist_pitch_joint, axis: [0, 1, 0], range: [-0.52, 0.52], motor: waist}
    inertial: {mass: 9.598, pos: [0.00331658, 0.000261533, 0.179856], quat: [0.999831, 0.000376204, 0.0179895, -0.00377704], diaginertia: [0.12407, 0.111951, 0.0325382]}
    geoms:
      - {type: box, pos: [0.01, 0, 0.15], half_size: [0.068, 0.09, 0.15], role: collision, color: light}
      - {type: capsule, fromto: [0.006, 0, 0.345, 0.006, 0, 0.405], radius: 0.07, role: collision, color: dark}
  left_shoulder_pitch_link:
    parent: torso_link
    pos: [0.0039563, 0.10022, 0.23778]
    quat: [0.990264, 0.139201, 1.38722e-05, -9.86868e-05]
    joint: {name: left_shoulder_pitch_joint, axis: [0, 1, 0], range: [-3.0892, 2.6704], motor: arm}
    inertial: {mass: 0.718, pos: [0, 0.035892, -0.011628], quat: [0.654152, 0.0130458, -0.326267, 0.68225], diaginertia: [0.000465864, 0.000432842, 0.000406394]}
    geoms:
      - {type: capsule, fromto: [0, 0.012, -0.005, 0, 0.055, -0.012], radius: 0.035, role: collision, color: light}
  left_shoulder_roll_link:
    parent: left_shoulder_pitch_link
    pos: [0, 0.038, -0.013831]
    quat: [0.990268, -0.139172, 0, 0]
    joint: {name: left_shoulder_roll_joint, axis: [1, 0, 0], range: [-1.5882, 2.2515], motor: arm}
    inertial: {mass: 0.643, pos: [-0.000227, 0.00727, -0.063243], quat: [0.701256, -0.0196223, -0.00710317, 0.712604], diaginertia: [0.000691311, 0.000618011, 0.000388977]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.015, -0.004, 0.006, -0.09], radius: 0.035, role: collision, color: light}
  left_shoulder_yaw_link:
    parent: left_shoulder_roll_link
    pos: [0, 0.00624, -0.1032]
    joint: {name: left_shoulder_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618], motor: arm}
    inertial: {mass: 0.734, pos: [0.010773, -0.002949, -0.072009], quat: [0.716879, -0.0964829, -0.0679942, 0.687134], diaginertia: [0.00106187, 0.00103217, 0.000400661]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.01, 0.012, 0, -0.075], radius: 0.034, role: collision, color: light}
  left_elbow_link:
    parent: left_shoulder_yaw_link
    pos: [0.015783, 0, -0.080518]
    joint: {name: left_elbow_joint, axis: [0, 1, 0], range: [-1.0472, 2.0944], motor: arm}
    inertial: {mass: 0.6, pos: [0.064956, 0.004454, -0.010062], quat: [0.541765, 0.636132, 0.388821, 0.388129], diaginertia: [0.000443035, 0.000421612, 0.000259353]}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.09, 0.0018879, -0.009], radius: 0.03, role: collision, color: light}
  left_wrist_roll_link:
    parent: left_elbow_link
    pos: [0.1, 0.00188791, -0.01]
    joint: {name: left_wrist_roll_joint, axis: [1, 0, 0], range: [-1.97222, 1.97222], motor: wrist_roll}
    inertial: {mass: 0.085445, pos: [0.0171394, 0.000537591, 4.8864e-07], quat: [0.575338, 0.411667, -0.574906, 0.411094], diaginertia: [5.48211e-05, 4.96646e-05, 3.57798e-05]}
    geoms:
      - {type: cylinder, fromto: [0, 0, 0, 0.04, 0, 0], radius: 0.03, role: collision, color: light}
  left_wrist_pitch_link:
    parent: left_wrist_roll_link
    pos: [0.038, 0, 0]
    joint: {name: left_wrist_pitch_joint, axis: [0, 1, 0], range: [-1.61443, 1.61443], motor: wrist}
    inertial: {mass: 0.48405, pos: [0.0229999, -0.00111685, -0.00111658], quat: [0.249998, 0.661363, 0.293036, 0.643608], diaginertia: [0.000430353, 0.000429873, 0.000164648]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.04, 0, 0], radius: 0.0285, role: collision, color: light}
  left_wrist_yaw_link:
    parent: left_wrist_pitch_link
    pos: [0.046, 0, 0]
    joint: {name: left_wrist_yaw_joint, axis: [0, 0, 1], range: [-1.61443, 1.61443], motor: wrist}
    inertial: {mass: 0.254576, pos: [0.0708244, 0.000191745, 0.00161742], quat: [0.510571, 0.526295, 0.468078, 0.493188], diaginertia: [0.000646113, 0.000559993, 0.000147566]}
    geoms:
      - {type: cylinder, fromto: [0, 0, 0, 0.0415, 0, 0], radius: 0.03, role: collision, color: light}
      - {type: box, pos: [0.0966, 0.003, 0], half_size: [0.055, 0.024, 0.043], role: collision, color: dark}
  left_hand_thumb_0_link:
    parent: left_wrist_yaw_link
    pos: [0.067, 0.003, 0]
    joint: {name: left_hand_thumb_0_joint, axis: [0, 1, 0], range: [-1.0472, 1.0472], motor: hand_thumb_0}
    inertial: {mass: 0.0862, pos: [0, -0.0162, 0], diaginertia: [1.51643e-05, 1.293e-05, 1.51643e-05]}
    geoms:
      - {type: box, pos: [0, -0.0162, 0], half_size: [0.015, 0.0174, 0.015], role: collision, color: dark}
  left_hand_thumb_1_link:
    parent: left_hand_thumb_0_link
    pos: [-0.0025, -0.0193, 0]
    joint: {name: left_hand_thumb_1_joint, axis: [0, 0, 1], range: [-0.724312, 1.0472], motor: hand}
    inertial: {mass: 0.0589, pos: [0, -0.025, 0], diaginertia: [2.22249e-05, 4.2408e-06, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0, -0.005, 0, 0, -0.045, 0], radius: 0.012, role: collision, color: light}
  left_hand_thumb_2_link:
    parent: left_hand_thumb_1_link
    pos: [0, -0.0458, 0]
    joint: {name: left_hand_thumb_2_joint, axis: [0, 0, 1], range: [0, 1.74533], motor: hand}
    inertial: {mass: 0.0203, pos: [0, -0.0305, 0], diaginertia: [9.629e-06, 1.2281e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0, -0.005, 0, 0, -0.056, 0], radius: 0.011, role: collision, color: light}
  left_hand_index_0_link:
    parent: left_wrist_yaw_link
    pos: [0.1192, 0.0046, 0.0285]
    joint: {name: left_hand_index_0_joint, axis: [0, 0, 1], range: [-1.5708, 0], motor: hand}
    inertial: {mass: 0.0589, pos: [0.025, 0, 0], diaginertia: [4.2408e-06, 2.22249e-05, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.045, 0, 0], radius: 0.012, role: collision, color: light}
  left_hand_index_1_link:
    parent: left_hand_index_0_link
    pos: [0.0458, 0, 0]
    joint: {name: left_hand_index_1_joint, axis: [0, 0, 1], range: [-1.74533, 0], motor: hand}
    inertial: {mass: 0.0203, pos: [0.0305, 0, 0], diaginertia: [1.2281e-06, 9.629e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.056, 0, 0], radius: 0.011, role: collision, color: light}
  left_hand_middle_0_link:
    parent: left_wrist_yaw_link
    pos: [0.1192, 0.0046, -0.0285]
    joint: {name: left_hand_middle_0_joint, axis: [0, 0, 1], range: [-1.5708, 0], motor: hand}
    inertial: {mass: 0.0589, pos: [0.025, 0, 0], diaginertia: [4.2408e-06, 2.22249e-05, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.045, 0, 0], radius: 0.012, role: collision, color: light}
  left_hand_middle_1_link:
    parent: left_hand_middle_0_link
    pos: [0.0458, 0, 0]
    joint: {name: left_hand_middle_1_joint, axis: [0, 0, 1], range: [-1.74533, 0], motor: hand}
    inertial: {mass: 0.0203, pos: [0.0305, 0, 0], diaginertia: [1.2281e-06, 9.629e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.056, 0, 0], radius: 0.011, role: collision, color: light}
  right_shoulder_pitch_link:
    parent: torso_link
    pos: [0.0039563, -0.10021, 0.23778]
    quat: [0.990264, -0.139201, 1.38722e-05, 9.86868e-05]
    joint: {name: right_shoulder_pitch_joint, axis: [0, 1, 0], range: [-3.0892, 2.6704], motor: arm}
    inertial: {mass: 0.718, pos: [0, -0.035892, -0.011628], quat: [0.68225, -0.326267, 0.0130458, 0.654152], diaginertia: [0.000465864, 0.000432842, 0.000406394]}
    geoms:
      - {type: capsule, fromto: [0, -0.012, -0.005, 0, -0.055, -0.012], radius: 0.035, role: collision, color: light}
  right_shoulder_roll_link:
    parent: right_shoulder_pitch_link
    pos: [0, -0.038, -0.013831]
    quat: [0.990268, 0.139172, 0, 0]
    joint: {name: right_shoulder_roll_joint, axis: [1, 0, 0], range: [-2.2515, 1.5882], motor: arm}
    inertial: {mass: 0.643, pos: [-0.000227, -0.00727, -0.063243], quat: [0.712604, -0.00710317, -0.0196223, 0.701256], diaginertia: [0.000691311, 0.000618011, 0.000388977]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.015, -0.004, -0.006, -0.09], radius: 0.035, role: collision, color: light}
  right_shoulder_yaw_link:
    parent: right_shoulder_roll_link
    pos: [0, -0.00624, -0.1032]
    joint: {name: right_shoulder_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618], motor: arm}
    inertial: {mass: 0.734, pos: [0.010773, 0.002949, -0.072009], quat: [0.687134, -0.0679942, -0.0964829, 0.716879], diaginertia: [0.00106187, 0.00103217, 0.000400661]}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.01, 0.012, 0, -0.075], radius: 0.034, role: collision, color: light}
  right_elbow_link:
    parent: right_shoulder_yaw_link
    pos: [0.015783, 0, -0.080518]
    joint: {name: right_elbow_joint, axis: [0, 1, 0], range: [-1.0472, 2.0944], motor: arm}
    inertial: {mass: 0.6, pos: [0.064956, -0.004454, -0.010062], quat: [0.388129, 0.388821, 0.636132, 0.541765], diaginertia: [0.000443035, 0.000421612, 0.000259353]}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.09, -0.0018879, -0.009], radius: 0.03, role: collision, color: light}
  right_wrist_roll_link:
    parent: right_elbow_link
    pos: [0.1, -0.00188791, -0.01]
    joint: {name: right_wrist_roll_joint, axis: [1, 0, 0], range: [-1.97222, 1.97222], motor: wrist_roll}
    inertial: {mass: 0.085445, pos: [0.0171394, -0.000537591, 4.8864e-07], quat: [0.411667, 0.575338, -0.411094, 0.574906], diaginertia: [5.48211e-05, 4.96646e-05, 3.57798e-05]}
    geoms:
      - {type: cylinder, fromto: [0, 0, 0, 0.04, 0, 0], radius: 0.03, role: collision, color: light}
  right_wrist_pitch_link:
    parent: right_wrist_roll_link
    pos: [0.038, 0, 0]
    joint: {name: right_wrist_pitch_joint, axis: [0, 1, 0], range: [-1.61443, 1.61443], motor: wrist}
    inertial: {mass: 0.48405, pos: [0.0229999, 0.00111685, -0.00111658], quat: [0.643608, 0.293036, 0.661363, 0.249998], diaginertia: [0.000430353, 0.000429873, 0.000164648]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.04, 0, 0], radius: 0.0285, role: collision, color: light}
  right_wrist_yaw_link:
    parent: right_wrist_pitch_link
    pos: [0.046, 0, 0]
    joint: {name: right_wrist_yaw_joint, axis: [0, 0, 1], range: [-1.61443, 1.61443], motor: wrist}
    inertial: {mass: 0.254576, pos: [0.0708244, -0.000191745, 0.00161742], quat: [0.493188, 0.468078, 0.526295, 0.510571], diaginertia: [0.000646113, 0.000559993, 0.000147566]}
    geoms:
      - {type: cylinder, fromto: [0, 0, 0, 0.0415, 0, 0], radius: 0.03, role: collision, color: light}
      - {type: box, pos: [0.0966, -0.003, 0], half_size: [0.055, 0.024, 0.043], role: collision, color: dark}
  right_hand_thumb_0_link:
    parent: right_wrist_yaw_link
    pos: [0.067, -0.003, 0]
    joint: {name: right_hand_thumb_0_joint, axis: [0, 1, 0], range: [-1.0472, 1.0472], motor: hand_thumb_0}
    inertial: {mass: 0.0862, pos: [0, 0.0162, 0], diaginertia: [1.51643e-05, 1.293e-05, 1.51643e-05]}
    geoms:
      - {type: box, pos: [0, 0.0162, 0], half_size: [0.015, 0.0174, 0.015], role: collision, color: dark}
  right_hand_thumb_1_link:
    parent: right_hand_thumb_0_link
    pos: [-0.0025, 0.0193, 0]
    joint: {name: right_hand_thumb_1_joint, axis: [0, 0, 1], range: [-1.0472, 0.724312], motor: hand}
    inertial: {mass: 0.0589, pos: [0, 0.025, 0], diaginertia: [2.22249e-05, 4.2408e-06, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0, 0.005, 0, 0, 0.045, 0], radius: 0.012, role: collision, color: light}
  right_hand_thumb_2_link:
    parent: right_hand_thumb_1_link
    pos: [0, 0.0458, 0]
    joint: {name: right_hand_thumb_2_joint, axis: [0, 0, 1], range: [-1.74533, 0], motor: hand}
    inertial: {mass: 0.0203, pos: [0, 0.0305, 0], diaginertia: [9.629e-06, 1.2281e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0, 0.005, 0, 0, 0.056, 0], radius: 0.011, role: collision, color: light}
  right_hand_index_0_link:
    parent: right_wrist_yaw_link
    pos: [0.1192, -0.0046, 0.0285]
    joint: {name: right_hand_index_0_joint, axis: [0, 0, 1], range: [0, 1.5708], motor: hand}
    inertial: {mass: 0.0589, pos: [0.025, 0, 0], diaginertia: [4.2408e-06, 2.22249e-05, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.045, 0, 0], radius: 0.012, role: collision, color: light}
  right_hand_index_1_link:
    parent: right_hand_index_0_link
    pos: [0.0458, 0, 0]
    joint: {name: right_hand_index_1_joint, axis: [0, 0, 1], range: [0, 1.74533], motor: hand}
    inertial: {mass: 0.0203, pos: [0.0305, 0, 0], diaginertia: [1.2281e-06, 9.629e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.056, 0, 0], radius: 0.011, role: collision, color: light}
  right_hand_middle_0_link:
    parent: right_wrist_yaw_link
    pos: [0.1192, -0.0046, -0.0285]
    joint: {name: right_hand_middle_0_joint, axis: [0, 0, 1], range: [0, 1.5708], motor: hand}
    inertial: {mass: 0.0589, pos: [0.025, 0, 0], diaginertia: [4.2408e-06, 2.22249e-05, 2.22249e-05]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.045, 0, 0], radius: 0.012, role: collision, color: light}
  right_hand_middle_1_link:
    parent: right_hand_middle_0_link
    pos: [0.0458, 0, 0]
    joint: {name: right_hand_middle_1_joint, axis: [0, 0, 1], range: [0, 1.74533], motor: hand}
    inertial: {mass: 0.0203, pos: [0.0305, 0, 0], diaginertia: [1.2281e-06, 9.629e-06, 9.629e-06]}
    geoms:
      - {type: capsule, fromto: [0.005, 0, 0, 0.056, 0, 0], radius: 0.011, role: collision, color: light}
