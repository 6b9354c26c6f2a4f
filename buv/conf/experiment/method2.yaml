# @package _global_
# Table I, method 2: prioritized replay (eq. 16) + decaying exploration noise (eq. 20).
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: decay
  - override /target_update: soft
  - override /supervision: none
