# CrossQ: SAC without target networks, batch-normalised critics (target_update is unused).
defaults:
  - /schema/algo/crossq@_here_  # its dataclass, buv.algorithms.registry.crossq
  - _self_
