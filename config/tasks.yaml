# The paper's four evaluation tasks in the fake G1 (python/egohumanoid/tasks). Units in key names.
# Loaded by egohumanoid/tasks/config.py into frozen dataclasses that reject unknown keys.
#
# Frames: every layout is written in the task frame: x forward from the robot's nominal start, z up,
# origin on the floor under the pelvis. Per trial the robot's start (x, y, yaw) and the objects are
# perturbed from the trial seed within the ranges below (chosen so the task stays feasible: the robot
# walks at most ~0.6 m/s and reaches ~0.37 m in front of the pelvis).
#
# Scene families: `lab` is one fixed style per task (its layout still jitters per trial);
# `generalized` lists at least 8 styles per task, of which `held_out` are never used for
# demonstrations, only for evaluation (`egohumanoid tasks scene --family heldout`).

common:
  arena_radius_m: 3.5            # a trial ends when the pelvis leaves this disc around the start (the room is larger)
  detector_rate_hz: 20.0         # stage detectors evaluate the state at the policy rate
  start_yaw_deg: [-8.0, 8.0]     # robot start heading perturbation [deg]
  start_lateral_m: [-0.15, 0.15] # robot start sideways perturbation [m]
  camera_pos_jitter_m: 0.01      # head camera position jitter per axis (uniform +-) [m]
  camera_pitch_jitter_deg: 2.0   # head camera pitch jitter (uniform +-) [deg]
  distractors: [2, 6]            # distractor objects per generalized scene (lab: none)
  distractor_clearance_m: 0.35   # distractors keep this far from furniture, the robot's path and each other

# Thresholds shared by the predicates (python/egohumanoid/tasks/predicates.py), each with its reason.
thresholds:
  closed_min: 0.5                # a hand is closed at measured curl closure >= this (the grasp attaches at a commanded 0.5)
  open_max: 0.3                  # a hand is open below this (the grasp releases at a commanded 0.25; fingers lag the command)
  palm_margin_m: 0.06            # a palm holds an object when within the object's box grown by this (palms touch the sides)
  withdraw_m: 0.10               # hands are withdrawn when both palms are this far outside the placed object's box
  rest_speed_m_s: 0.03           # an object is at rest below this COM speed (settling jitter of a box on a support is mm/s)
  rest_ang_speed_rad_s: 0.3      # ... and below this angular speed
  rest_s: 0.5                    # placed/inside must hold this long (the issue's "at rest for 0.5 s")
  drop_grace_s: 0.25             # an object not held for this long during a carry is dropped (filters a 1-frame flicker)
  stop_speed_m_s: 0.05           # the robot is stopped below this pelvis speed (the base follower settles in ~0.5 s)
  stop_yaw_rate_rad_s: 0.1       # ... and below this yaw rate
  carry_rel_speed_m_s: 0.25      # a held object moves with the palm: COM speed minus palm speed below this
  tilt_max_deg: 20.0             # the cart counts as upright (controlled push) below this tilt

tasks:
  pillow_placement:
    instruction: "carry the pillow to the bed and place it at the head of the bed"
    time_limit_s: 40.0             # walking 2.5 m takes ~6 s, squat and place ~6 s: generous for a policy
    start_distance_m: [1.5, 2.5]   # from the pelvis to the bed's near edge (the issue's 1.5-2.5 m)
    target_lateral_m: [-0.25, 0.25]  # head region centre sideways from the start line
    reach_m: 0.75                  # S1: stop with the head region centre within this of the pelvis (xy)
    stop_front_m: [0.05, 0.60]     # S1: pelvis this far in front of the bed's near edge (outside, close enough)
  trash_disposal:
    instruction: "carry the trash to the bin and put it in through the opening"
    time_limit_s: 35.0
    start_distance_m: [1.5, 2.5]   # pelvis to the container's front face
    target_lateral_m: [-0.2, 0.2]  # opening centre sideways from the start line
    reach_m: 0.65                  # S1: opening centre within this of the pelvis (xy)
    stop_front_m: [0.15, 0.55]     # S1: pelvis this far in front of the front face
    facing_tol_deg: 25.0           # S1: pelvis heading within this of squarely facing the front (the hand, not the pelvis, lines up with the opening)
  toy_transfer:
    instruction: "pick up the toy from the stand with both hands, carry it to the table and put it down"
    time_limit_s: 60.0
    start_distance_m: [0.9, 1.4]   # pelvis to the stand's near edge
    target_lateral_m: [-0.15, 0.15]  # toy sideways from the start line
    table_distance_m: [1.6, 2.4]   # table region centre sideways (left or right, from the seed) of the start
    reach_m: 0.6                   # S1/S3: toy (table region) centre within this of the pelvis (xy)
    facing_tol_deg: 25.0
    lift_m: 0.04                   # S2: the toy's COM this far above its start height
    hold_s: 0.5                    # S2: held with both hands (and lifted) this long
  cart_stowing:
    instruction: "push the cart next to the table, put the toy in the basket and push the cart on"
    time_limit_s: 60.0
    start_distance_m: [1.2, 1.6]   # how far the cart must travel for the toy to come within reach
    target_lateral_m: [-0.1, 0.1]  # table sideways jitter
    left_reach_m: 0.55             # S1: toy within this of the left shoulder point (pelvis + 0.15 m left, xy)
    push_m: 0.5                    # S4: cart moves this far (xy) after the toy is stowed
    handle_margin_m: 0.06          # a palm holds the handle within the handle bar's box grown by this

families:
  pillow_placement:
    lab: camp_bed_lab
    generalized: [bedroom_oak, bedroom_linen, bedroom_navy, bedroom_sage, bedroom_rose, bedroom_slate,
                  bedroom_attic, bedroom_loft]
    held_out: [bedroom_attic, bedroom_loft]
  trash_disposal:
    lab: lab_bin
    generalized: [garden_green, garden_brown, garden_grey, patio_blue, kitchen_steel, office_black,
                  yard_terracotta, street_orange]
    held_out: [yard_terracotta, street_orange]
  toy_transfer:
    lab: lab_stand
    generalized: [home_cabinet, home_secretaire, home_dresser, home_sideboard, home_nightstand, home_bookcase,
                  home_chest, home_counter]
    held_out: [home_chest, home_counter]
  cart_stowing:
    lab: lab_table_cart
    generalized: [store_snacks, store_drinks, store_bakery, store_produce, store_household, store_toys,
                  store_pharmacy, store_kiosk]
    held_out: [store_pharmacy, store_kiosk]
