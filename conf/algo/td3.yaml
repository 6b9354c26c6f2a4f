# Fig. 7 baseline: twin critics, delayed actor, target-policy smoothing.
# Schema and per-key docs: buv.algorithms.registry.td3.
defaults:
  - td3_schema
  - _self_
