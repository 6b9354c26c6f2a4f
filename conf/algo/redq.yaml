# REDQ: SAC with an ensemble of 10 critics, the target's min over a random 2 of them.
# Its paper pairs it with many updates per frame: raise collector.utd_ratio to use that.
# Schema and per-key docs: buv.algorithms.registry.redq.
defaults:
  - redq_schema
  - _self_
