# @package _global_
# Table I, method 3: asynchronous (periodic) target updates (eq. 19) only, at the periods of
# conf/target_update/asynchronous.yaml (FA=10, FQ=1), which methods 4 and 5 share.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: uniform
  - override /exploration: none
  - override /target_update: asynchronous
  - override /supervision: none

