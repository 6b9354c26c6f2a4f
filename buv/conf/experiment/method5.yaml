# @package _global_
# Table I, method 5: prioritized replay + periodic target updates + supervision, no noise.
defaults:
  - override /algo: ddpg
  - override /replay: prioritized
  - override /exploration: none
  - override /target_update: periodic
  - override /supervision: pid

replay:
  n_steps: 1   # eq. 14's one-step TD target, as the paper (buv/conf/config.yaml's default is 3)
