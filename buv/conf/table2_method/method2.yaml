# @package _global_
# Table II arm: Table I's method 2 (buv/conf/experiment/method2.yaml), selectable inside a sweep.
defaults:
  - /experiment/method2
