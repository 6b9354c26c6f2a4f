# @package _global_
# Fig. 7 arm: SAC explores through its own stochastic (TanhNormal) policy, so no eq. 20 noise on
# top (docs/DESIGN-training.md: exploration.kind=none is the natural preset for SAC).
defaults:
  - override /algo: sac
  - override /exploration: none
