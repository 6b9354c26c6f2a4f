# @package _global_
# Table II arm: Table I's method 1 (buv/conf/experiment/method1.yaml), selectable inside a sweep.
defaults:
  - /experiment/method1
