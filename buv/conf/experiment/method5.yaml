# @package _global_
# Table I, method 5: prioritized replay + asynchronous target updates (method 3's,
# conf/target_update/asynchronous.yaml) + supervision, no noise. Until 2026-12-17 it ran
# target_update: periodic (FA=2, FQ=1): the committed Table II runs of that definition are filed
# as `+table2_method=method5 target_update=periodic` (docs/results.md).
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: none
  - override /target_update: asynchronous
  - override /supervision: pid
