# @package _global_
# Fig. 7 arm: DDPG (Algorithm 1) with eq. 20's decaying exploration noise.
defaults:
  - override /algo: ddpg
  - override /exploration: decay
