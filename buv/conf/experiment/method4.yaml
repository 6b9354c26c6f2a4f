# @package _global_
# Table I, method 4: all four tricks -- prioritized replay, exploration noise, asynchronous target
# updates (method 3's, conf/target_update/asynchronous.yaml) and PID supervision (eq. 18).
# Until 2026-12-17 it ran target_update: periodic (FA=2, FQ=1): the committed Table II runs of
# that definition are filed as `+table2_method=method4 target_update=periodic` (docs/results.md).
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: decay
  - override /target_update: asynchronous
  - override /supervision: pid
