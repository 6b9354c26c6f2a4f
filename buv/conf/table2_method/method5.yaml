# @package _global_
# Table II arm: Table I's method 5 (buv/conf/experiment/method5.yaml), selectable inside a sweep.
defaults:
  - /experiment/method5
