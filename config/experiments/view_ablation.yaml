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
notes: 'Needs a raw-frame export of the human episodes (`human_view: raw`), which `egohumanoid dataset build` does
  not have yet: the raw datasets'' stage stops with that message.'
