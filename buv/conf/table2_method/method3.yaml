# @package _global_
# Table II arm: Table I's method 3 (buv/conf/experiment/method3.yaml), selectable inside a sweep.
defaults:
  - /experiment/method3
