# The paper's main study (issue 25, plan 1). docs/results/ANALYSIS.md fixes the analysis. At paper scale this is
# far beyond one machine's day: `egohumanoid experiment run main --budget H` prints the estimate first.
name: main
description: 'The paper''s main comparison (Sec. V-B, Fig. 4, Table I): per task 100 lab robot episodes and 300
  human episodes from the six non-held-out generalized styles; robot-only, human-only and co-training (the paper''s
  ratio per task: Pillow 1:2, Trash 1:1, Toy and Cart 2:1), evaluated in the lab, in the generalized styles the
  human data covers and in the two held-out styles no data covers; two controls (borrowed human actions; robot-only
  for co-training''s steps).'
datasets:
  pillow_robot:
    task: pillow_placement
    robot_episodes: 100
    seed: 0
  pillow_human:
    task: pillow_placement
    human_episodes: 300
    seed: 0
  trash_robot:
    task: trash_disposal
    robot_episodes: 100
    seed: 0
  trash_human:
    task: trash_disposal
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
  cart_robot:
    task: cart_stowing
    robot_episodes: 100
    seed: 0
  cart_human:
    task: cart_stowing
    human_episodes: 300
    seed: 0
defaults:
  select:
    seed: 230502
    trials: 10
cells:
- name: pillow_robot_only
  method: robot_only
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  config: robot_only
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
- name: pillow_cotrain
  method: cotrain
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
  config: cotrain_1to2
  set:
    epochs: 20
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
  group:
    ratio: '1:2'
- name: pillow_human_only
  method: human_only
  task: pillow_placement
  data:
  - dataset: pillow_human
    kind: human
  config: human_only
  set:
    epochs: 8
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: pillow_robot_only_long
  method: robot_only_long
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  config: robot_only
  set:
    epochs: 64
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: pillow_cotrain_borrowed
  method: cotrain_borrowed
  task: pillow_placement
  data:
  - dataset: pillow_robot
    kind: robot
  - dataset: pillow_human
    kind: human
    actions_from: other
  config: cotrain_1to2
  set:
    epochs: 20
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
  group:
    ratio: '1:2'
- name: trash_robot_only
  method: robot_only
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  config: robot_only
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
- name: trash_cotrain
  method: cotrain
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  - dataset: trash_human
    kind: human
  config: cotrain
  set:
    epochs: 20
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
  group:
    ratio: '1:1'
- name: trash_human_only
  method: human_only
  task: trash_disposal
  data:
  - dataset: trash_human
    kind: human
  config: human_only
  set:
    epochs: 8
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: trash_robot_only_long
  method: robot_only_long
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  config: robot_only
  set:
    epochs: 40
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: trash_cotrain_borrowed
  method: cotrain_borrowed
  task: trash_disposal
  data:
  - dataset: trash_robot
    kind: robot
  - dataset: trash_human
    kind: human
    actions_from: other
  config: cotrain
  set:
    epochs: 20
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
  group:
    ratio: '1:1'
- name: toy_robot_only
  method: robot_only
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  config: robot_only
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
- name: toy_cotrain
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
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
  group:
    ratio: '2:1'
- name: toy_human_only
  method: human_only
  task: toy_transfer
  data:
  - dataset: toy_human
    kind: human
  config: human_only
  set:
    epochs: 8
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: toy_robot_only_long
  method: robot_only_long
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  config: robot_only
  set:
    epochs: 32
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: toy_cotrain_borrowed
  method: cotrain_borrowed
  task: toy_transfer
  data:
  - dataset: toy_robot
    kind: robot
  - dataset: toy_human
    kind: human
    actions_from: other
  config: cotrain_2to1
  set:
    epochs: 20
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
  group:
    ratio: '2:1'
- name: cart_robot_only
  method: robot_only
  task: cart_stowing
  data:
  - dataset: cart_robot
    kind: robot
  config: robot_only
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
- name: cart_cotrain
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
  seeds: [0, 1]
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 40
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 40
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 40
  group:
    ratio: '2:1'
- name: cart_human_only
  method: human_only
  task: cart_stowing
  data:
  - dataset: cart_human
    kind: human
  config: human_only
  set:
    epochs: 8
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: cart_robot_only_long
  method: robot_only_long
  task: cart_stowing
  data:
  - dataset: cart_robot
    kind: robot
  config: robot_only
  set:
    epochs: 32
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
- name: cart_cotrain_borrowed
  method: cotrain_borrowed
  task: cart_stowing
  data:
  - dataset: cart_robot
    kind: robot
  - dataset: cart_human
    kind: human
    actions_from: other
  config: cotrain_2to1
  set:
    epochs: 20
  evals:
  - name: lab
    scene: lab
    seed: 230501
    trials: 20
  - name: generalized
    scene: generalized
    seed: 230503
    trials: 20
  - name: heldout
    scene: heldout
    seed: 230505
    trials: 20
  group:
    ratio: '2:1'
comparisons:
- name: cotrain_vs_robot_only_lab
  claim: co-training beats robot-only (lab)
  baseline: robot_only
  treatment: cotrain
  eval: lab
  metric: score
  paper:
    pillow_placement: [0.59, 0.78]
    trash_disposal: [0.59, 0.78]
    toy_transfer: [0.59, 0.78]
    cart_stowing: [0.59, 0.78]
- name: cotrain_vs_robot_only_lab_success
  claim: co-training succeeds more often than robot-only (lab)
  baseline: robot_only
  treatment: cotrain
  eval: lab
  metric: success
  expect: greater
- name: cotrain_vs_robot_only_generalized
  claim: co-training beats robot-only (generalized)
  baseline: robot_only
  treatment: cotrain
  eval: generalized
  metric: score
  paper:
    pillow_placement: [0.0, 0.975]
    trash_disposal: [0.55, 0.875]
    toy_transfer: [0.375, 0.7875]
    cart_stowing: [0.3125, 0.65]
- name: cotrain_vs_robot_only_generalized_success
  claim: co-training succeeds more often than robot-only (generalized)
  baseline: robot_only
  treatment: cotrain
  eval: generalized
  metric: success
  expect: greater
- name: cotrain_vs_robot_only_heldout
  claim: co-training beats robot-only in styles neither saw
  baseline: robot_only
  treatment: cotrain
  eval: heldout
  metric: score
  expect: greater
- name: human_only_vs_robot_only_generalized
  claim: 'human-only beats robot-only in the generalized styles (Table I: navigation transfers)'
  baseline: robot_only
  treatment: human_only
  eval: generalized
  metric: score
  paper:
    pillow_placement: [0.0, 0.975]
    trash_disposal: [0.55, 0.9]
    toy_transfer: [0.375, 0.7]
    cart_stowing: [0.3125, 0.2625]
- name: navigation_transfers_s1
  claim: 'navigation transfers from human data alone (Table I s1: human-only vs robot-only)'
  baseline: robot_only
  treatment: human_only
  eval: generalized
  metric: stage:1
  tasks: [pillow_placement, trash_disposal]
  paper:
    pillow_placement: [0.0, 1.0]
    trash_disposal: [0.65, 1.0]
- name: precise_manipulation_needs_robot_data
  claim: 'precise manipulation needs robot data (Table I Cart s2: human-only 5 % vs robot-only 15 %, co-training
    60 %)'
  baseline: human_only
  treatment: cotrain
  eval: generalized
  metric: stage:2
  tasks: [cart_stowing]
  paper:
    cart_stowing: [0.05, 0.6]
- name: transfer_not_more_images
  claim: co-training beats the same images with another episode's actions (transfer, not more data)
  baseline: cotrain_borrowed
  treatment: cotrain
  eval: generalized
  metric: score
  expect: greater
- name: transfer_not_more_steps
  claim: co-training beats robot-only trained as many steps
  baseline: robot_only_long
  treatment: cotrain
  eval: generalized
  metric: score
  expect: greater
figures: [fig4, table1]
paper:
  lab:
    pillow_placement:
      robot_only: 0.59
      cotrain: 0.78
    trash_disposal:
      robot_only: 0.59
      cotrain: 0.78
    toy_transfer:
      robot_only: 0.59
      cotrain: 0.78
    cart_stowing:
      robot_only: 0.59
      cotrain: 0.78
  generalized:
    pillow_placement:
      robot_only: 0.0
      human_only: 0.975
      cotrain: 0.975
    trash_disposal:
      robot_only: 0.55
      human_only: 0.9
      cotrain: 0.875
    toy_transfer:
      robot_only: 0.375
      human_only: 0.7
      cotrain: 0.7875
    cart_stowing:
      robot_only: 0.3125
      human_only: 0.2625
      cotrain: 0.65
  table1:
    generalized:
      pillow_placement:
        robot_only: [0, 0]
        human_only: [100, 95]
        cotrain: [100, 95]
      trash_disposal:
        robot_only: [65, 45]
        human_only: [100, 80]
        cotrain: [100, 75]
      toy_transfer:
        robot_only: [100, 50, 0, 0]
        human_only: [100, 100, 45, 35]
        cotrain: [100, 100, 60, 55]
      cart_stowing:
        robot_only: [100, 15, 5, 5]
        human_only: [100, 5, 0, 0]
        cotrain: [100, 60, 50, 50]
notes: 'The paper''s per-task bars of Fig. 4 are only in its figure. In the lab the numbers beside ours are its
  four-task in-domain averages (78 % vs 59 %); in the generalized styles they are each task''s mean of its Table
  I stage rates (Table I is the generalization setting: its robot-only stage rates average to the text''s 31 %;
  its co-training ones to 79 %, the text says 82 %). Training budgets: robot-only 20 epochs of the robot samples
  (its per-task model recipe, issue 23); co-training 20 robot epochs at the paper''s ratio (so more steps); human-only
  8 epochs of the human samples (about co-training 1:1''s human epochs); the long robot-only control as many steps
  as co-training. Where the simulation idealises the paper: the synthetic human walks at the bins'' pace and turns
  before translating, and its frames are view-aligned with the simulator''s true depth, not MoGe''s; both may flatter
  transfer.'
