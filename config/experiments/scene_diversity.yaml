# Scene diversity of the human data (issue 25, plan 4).
name: scene_diversity
description: 'Scene diversity of the human data (Sec. V-F, Table II): Trash Disposal, 100 robot + 300 human demos
  from 0 / 1 / 2 / 3 human styles, evaluated zero-shot in the held-out styles. One 900-episode human build over
  the first 3 styles (300 each); each cell takes 300 of them round-robin over its K styles at load time.'
datasets:
  trash_robot:
    task: trash_disposal
    robot_episodes: 100
    seed: 0
  trash_human3:
    task: trash_disposal
    human_episodes: 900
    seed: 0
    human_styles: 3
defaults:
  select:
    seed: 230502
    trials: 10
  seeds: [0]
  evals:
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
cells:
- name: trash_s0
  method: robot_only
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  config: robot_only
  group:
    human_scenes: 0
- name: trash_s1
  method: cotrain_s1
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  - dataset: trash_human3
    kind: human
    episodes: 300
    styles: 1
  config: cotrain
  set:
    epochs: 20
  group:
    human_scenes: 1
- name: trash_s2
  method: cotrain_s2
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  - dataset: trash_human3
    kind: human
    episodes: 300
    styles: 2
  config: cotrain
  set:
    epochs: 20
  group:
    human_scenes: 2
- name: trash_s3
  method: cotrain_s3
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  - dataset: trash_human3
    kind: human
    episodes: 300
    styles: 3
  config: cotrain
  set:
    epochs: 20
  group:
    human_scenes: 3
comparisons:
- name: three_scenes_vs_robot_only
  claim: co-training on 3 human scenes beats robot-only zero-shot
  baseline: robot_only
  treatment: cotrain_s3
  eval: heldout
  paper:
    trash_disposal: [0.575, 0.825]
- name: three_scenes_vs_one
  claim: 3 human scenes beat 1 at the same 300 demos
  baseline: cotrain_s1
  treatment: cotrain_s3
  eval: heldout
  paper:
    trash_disposal: [0.75, 0.825]
figures: [scene_table]
paper:
  heldout:
    trash_disposal:
      robot_only: 0.575
      cotrain_s1: 0.75
      cotrain_s2: 0.75
      cotrain_s3: 0.825
notes: The paper evaluates in one novel scene; here the two held-out styles alternate over the trials.
