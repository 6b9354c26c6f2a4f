# @package _global_
# Fig. 7 arm: SAC explores through its own stochastic (TanhNormal) policy, so no eq. 20 noise on
# top (standard SAC adds none: exploration.kind=none is its natural preset).
defaults:
  - override /algo: sac
  - override /exploration: none
