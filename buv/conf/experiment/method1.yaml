# @package _global_
# Table I, method 1: plain DDPG -- uniform replay, no exploration noise, soft target updates
# every step, no supervision.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: uniform
  - override /exploration: none
  - override /target_update: soft
  - override /supervision: none
