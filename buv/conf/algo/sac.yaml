# Fig. 7 baseline: TanhNormal actor, twin critics, tuned entropy temperature.
defaults:
  - /schema/algo/sac@_here_  # its dataclass, buv.algorithms.registry.sac
  - _self_
