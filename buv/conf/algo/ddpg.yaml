# The paper's algorithm (Algorithm 1).
defaults:
  - /schema/algo/ddpg@_here_  # its dataclass, buv.algorithms.registry.ddpg
  - _self_
