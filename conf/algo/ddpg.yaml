# The paper's algorithm (Algorithm 1). Schema and per-key docs: buv.algorithms.registry.ddpg.
defaults:
  - ddpg_schema
  - _self_
