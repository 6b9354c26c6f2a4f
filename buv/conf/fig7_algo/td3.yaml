# @package _global_
# Fig. 7 arm: TD3 (twin critics, delayed actor, target smoothing) with eq. 20's decaying noise.
defaults:
  - override /algo: td3
  - override /exploration: decay
