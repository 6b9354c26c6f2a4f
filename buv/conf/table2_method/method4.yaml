# @package _global_
# Table II arm: Table I's method 4 (buv/conf/experiment/method4.yaml), selectable inside a sweep.
defaults:
  - /experiment/method4
