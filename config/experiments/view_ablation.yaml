# View alignment ablation (issue 25, plan 3).
name: view_ablation
description: 'View alignment ablation (Sec. V-E): co-training with the human frames view-aligned (reprojected to
  the robot''s camera height) vs raw, Toy Transfer and Cart Stowing.'
datasets:
  toy_robot:
    task: toy_transfer
    robot_episodes: 100
    seed: 0
  toy_human:
    task: toy_transfer
    human_episodes: 300
    seed: 0
  toy_human_raw:
    task: toy_transfer
    human_episodes: 300
    seed: 0
    human_view: raw
  cart_robot:
    task: cart_stowing
    robot_episodes: 100
    seed: 0
  cart_human:
    task: cart_stowing
    human_episodes: 300
    seed: 0
  cart_human_raw:
    task: cart_stowing
    human_episodes: 300
    seed: 0
    human_view: raw
defaults:
  select:
    seed: 230502
    trials: 10
  seeds: [0]
  evals:
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
cells:
- name: toy_cotrain_aligned
  method: cotrain
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    view: aligned
- name: toy_cotrain_raw
  method: cotrain_raw_view
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human_raw
    kind: human
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    view: raw
- name: cart_cotrain_aligned
  method: cotrain
  task: cart_stowing
  data:
  - dataset: cart_robot
    kind: robot
  - dataset: cart_human
    kind: human
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    view: aligned
- name: cart_cotrain_raw
  method: cotrain_raw_view
  task: cart_stowing
  data:
  - dataset: cart_robot
    kind: robot
  - dataset: cart_human_raw
    kind: human
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    view: raw
comparisons:
- name: view_alignment_helps
  claim: view-aligned human frames beat raw ones (largest on Toy and Cart)
  baseline: cotrain_raw_view
  treatment: cotrain
  eval: generalized
  expect: greater
figures: [view_bars]
notes: 'The raw arm''s human data is the aligned build''s kept episodes exported again by `egohumanoid export lerobot
  --episode-tags` with their raw head-camera frames (640 x 360 stretched to 224 x 224, the paper''s resize) instead
  of the view-aligned ones (`human_view: raw`): same episodes, same labels, only the frames differ. The simulated
  human''s camera is at the human''s eye height with the human''s intrinsics, so raw frames differ from the robot''s
  in both height and field of view.'
