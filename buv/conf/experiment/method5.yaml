# @package _global_
# Table I, method 5: prioritized replay + periodic target updates + supervision, no noise.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: none
  - override /target_update: periodic
  - override /supervision: pid
