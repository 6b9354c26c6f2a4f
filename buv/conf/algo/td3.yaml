# Fig. 7 baseline: twin critics, delayed actor, target-policy smoothing.
defaults:
  - /schema/algo/td3@_here_  # its dataclass, buv.algorithms.registry.td3
  - _self_
