# Scaling human data x sampling ratio (issue 25, plan 2).
name: scaling
description: 'Scaling human demonstrations (Sec. V-D, Fig. 5): 0 / 100 / 200 / 300 human episodes (subsets of one
  300-episode build, chosen at load time) x robot:human 2:1, 1:1, 1:2, evaluated in the generalized styles; Pillow
  Placement and Toy Transfer (where the paper''s ratio preference differs).'
datasets:
  pillow_robot:
    task: pillow_placement
    robot_episodes: 100
    seed: 0
  pillow_human:
    task: pillow_placement
    human_episodes: 300
    seed: 0
  toy_robot:
    task: toy_transfer
    robot_episodes: 100
    seed: 0
  toy_human:
    task: toy_transfer
    human_episodes: 300
    seed: 0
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
- name: pillow_h0
  method: robot_only
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  config: robot_only
  group:
    human_episodes: 0
- name: pillow_h100_1to1
  method: cotrain_1to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 100
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '1:1'
- name: pillow_h200_1to1
  method: cotrain_1to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 200
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '1:1'
- name: pillow_h300_1to1
  method: cotrain_1to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 300
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '1:1'
- name: pillow_h100_2to1
  method: cotrain_2to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 100
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '2:1'
- name: pillow_h200_2to1
  method: cotrain_2to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 200
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '2:1'
- name: pillow_h300_2to1
  method: cotrain_2to1
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 300
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '2:1'
- name: pillow_h100_1to2
  method: cotrain_1to2
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 100
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '1:2'
- name: pillow_h200_1to2
  method: cotrain_1to2
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 200
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '1:2'
- name: pillow_h300_1to2
  method: cotrain_1to2
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    episodes: 300
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '1:2'
- name: toy_h0
  method: robot_only
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  config: robot_only
  group:
    human_episodes: 0
- name: toy_h100_1to1
  method: cotrain_1to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 100
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '1:1'
- name: toy_h200_1to1
  method: cotrain_1to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 200
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '1:1'
- name: toy_h300_1to1
  method: cotrain_1to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 300
  config: cotrain
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '1:1'
- name: toy_h100_2to1
  method: cotrain_2to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 100
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '2:1'
- name: toy_h200_2to1
  method: cotrain_2to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 200
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '2:1'
- name: toy_h300_2to1
  method: cotrain_2to1
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 300
  config: cotrain_2to1
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '2:1'
- name: toy_h100_1to2
  method: cotrain_1to2
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 100
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 100
    ratio: '1:2'
- name: toy_h200_1to2
  method: cotrain_1to2
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 200
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 200
    ratio: '1:2'
- name: toy_h300_1to2
  method: cotrain_1to2
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    episodes: 300
  config: cotrain_1to2
  set:
    epochs: 20
  group:
    human_episodes: 300
    ratio: '1:2'
comparisons:
- name: h300_vs_h0_cotrain_1to1
  claim: 300 human demos beat robot-only at 1:1
  baseline: robot_only
  treatment: cotrain_1to1
  eval: generalized
  where:
    human_episodes: 300
  expect: greater
- name: h300_vs_h0_cotrain_2to1
  claim: 300 human demos beat robot-only at 2:1
  baseline: robot_only
  treatment: cotrain_2to1
  eval: generalized
  where:
    human_episodes: 300
  expect: greater
- name: h300_vs_h0_cotrain_1to2
  claim: 300 human demos beat robot-only at 1:2
  baseline: robot_only
  treatment: cotrain_1to2
  eval: generalized
  where:
    human_episodes: 300
  expect: greater
figures: [fig5]
notes: Each co-training trains 20 epochs of the robot samples at its ratio (steps differ by ratio). The subsets
  are round-robin over the six styles (learn/subset.py), so 100 demos cover every style.
