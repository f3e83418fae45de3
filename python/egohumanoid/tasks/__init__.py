"""The paper's four evaluation tasks in the fake G1: scenes (lab and generalized families, per-trial
perturbations), stage predicates and per-trial scores. See the README section "Tasks"."""
