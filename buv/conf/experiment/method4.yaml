# @package _global_
# Table I, method 4: all four tricks -- prioritized replay, exploration noise, periodic target
# updates and PID supervision (eq. 18).
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: decay
  - override /target_update: periodic
  - override /supervision: pid
