# The harness end to end at the smallest size that exercises every stage (docs/results/ANALYSIS.md;
# the test suite runs it: tests/python/experiment/test_experiment_smoke.py). Nothing here measures
# the paper's claims: 2 robot + 2 human Trash Disposal episodes, the tiny test model for 60 steps,
# 1-second trials. Its comparison only exercises the analysis path (the verdict it gets is noise).
name: smoke
description: >
  The harness's smoke plan: a real `dataset build` (2 lab robot + 2 human Trash Disposal episodes),
  robot-only and co-training trainings of the tiny test model (60 steps, checkpoints every 20),
  selection on 1 lab validation start, and 20 paired lab trials of 1 simulated second each.
datasets:
  trash:
    task: trash_disposal
    robot_episodes: 2
    human_episodes: 2
    human_styles: 2
    seed: 0
defaults:
  task: trash_disposal
  config: tiny
  set: {steps: 60, save_every: 20}
  seeds: [0]
  select: {seed: 230502, trials: 1, time_limit_s: 1.0}
  evals:
    - {name: lab, scene: lab, seed: 230501, trials: 20, time_limit_s: 1.0}
cells:
  - name: robot_only
    method: robot_only
    data: [{dataset: trash, kind: robot}]
    set: {ratio: [1, 0]}
  - name: cotrain
    method: cotrain
    data: [{dataset: trash, kind: robot}, {dataset: trash, kind: human, episodes: 2, styles: 2}]
    set: {ratio: [1, 1]}
comparisons:
  - name: cotrain_vs_robot_only_lab
    claim: "co-training beats robot-only in the lab (smoke: the analysis path only)"
    baseline: robot_only
    treatment: cotrain
    eval: lab
    metric: score
    paper: {trash_disposal: [0.59, 0.78]}  # the paper's in-domain Average Score over its four tasks
figures: [fig4, table1]
paper:
  lab: {trash_disposal: {robot_only: 0.59, cotrain: 0.78}}
notes: >
  Smoke scale: the paper's numbers beside ours are its four-task in-domain averages, shown only so
  the table's layout is exercised.
