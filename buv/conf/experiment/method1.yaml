# @package _global_
# Table I, method 1: plain DDPG -- uniform replay, no exploration noise, soft target updates
# every step, no supervision.
defaults:
  - override /algo: ddpg
  - override /replay: uniform
  - override /exploration: none
  - override /target_update: soft
  - override /supervision: none

replay:
  n_steps: 1   # eq. 14's one-step TD target, as the paper (buv/conf/config.yaml's default is 3)
