# The simulated VR teleoperator (python/egohumanoid/demos/teleop.py): how a person driving the G1
# with a VR rig perturbs the task oracle's commands. Two operator tiers, as robomimic's PH
# (proficient-human) and MH (multi-human, mixed proficiency) data. Units in key names; ranges are
# [low, high] of a uniform draw per event. The noise goes into the executed commands only: the
# dataset's labels are what the robot then did (robot-log reader + aligner).
tiers:
  proficient:
    reaction_s: [0.2, 0.35]          # delay before starting a new motion / acting on a gripper (human
                                     # visuomotor reaction to a cue is 0.2-0.5 s; practised operators sit low)
    fine_slowdown: [1.15, 1.4]       # arm and height motions take this much longer than the oracle's
                                     # (teleoperated fine motions are slower than scripted ones)
    overshoot_p: 0.3                 # chance that an arm move overshoots its goal ...
    overshoot_frac: [0.05, 0.15]     # ... by this fraction of its length, then is corrected
    correction_s: [0.3, 0.5]         # the correcting move's duration
    wrist_stop_sigma_m: 0.004        # the corrected wrist ends this far (1 sigma, per axis) from the goal
    pause_p: 0.15                    # chance of a pause between two script segments ...
    pause_s: [0.2, 0.6]              # ... this long
    walk_overshoot_s: [0.0, 0.15]    # a walk keeps going this long past where it should stop (once per walk)
    walk_pause_rate_hz: 0.02         # mid-walk stops per second of walking
    dart_rate_hz: 0.15               # DART mistakes per second of walking (a wrong lateral / yaw bin, a forward
                                     # bin held on, an early stop), then corrected; marked and masked in training
    dart_s: [0.2, 0.8]               # how long one lasts
    dart_forward_min_m: 0.6          # a held forward bin only this far or further from the walk's goal
    stop_sigma_frac: 0.3             # the walk's goal is offset by this fraction of its tolerance (1 sigma)
  mixed:
    reaction_s: [0.25, 0.5]
    fine_slowdown: [1.25, 1.7]
    overshoot_p: 0.6
    overshoot_frac: [0.1, 0.3]
    correction_s: [0.4, 0.8]
    wrist_stop_sigma_m: 0.008
    pause_p: 0.35
    pause_s: [0.3, 1.0]
    walk_overshoot_s: [0.05, 0.3]
    walk_pause_rate_hz: 0.06
    dart_rate_hz: 0.2
    dart_s: [0.2, 0.8]
    dart_forward_min_m: 0.6
    stop_sigma_frac: 0.6
# Per-step bounds the perturbed commands keep below (a fraction of config/controller.yaml chunk.max_*,
# which rejects whole chunks beyond them): faster rows are spread over more steps.
rate_margin: 0.9
# A demonstration's time limit is the task's eval time limit (config/tasks.yaml) times this: a slow
# operator is still demonstrating (with the eval limit, the mixed tier's Toy Transfer and Cart
# Stowing episodes ran out of time in their last stage about every other time, all of them
# otherwise on their way to success). Stages that fail still fail the episode.
episode_time_limit_factor: 1.5
