# REDQ: SAC with an ensemble of 10 critics, the target's min over a random 2 of them.
# Its paper pairs it with many updates per frame: raise collector.utd_ratio to use that.
defaults:
  - /schema/algo/redq@_here_  # its dataclass, buv.algorithms.registry.redq
  - _self_
