# @package _global_
# Table I, method 3: asynchronous (periodic) target updates (eq. 19) only.
defaults:
  - override /algo: ddpg
  - override /replay: uniform
  - override /exploration: none
  - override /target_update: periodic
  - override /supervision: none
