# CrossQ: SAC without target networks, batch-normalised critics (target_update is unused).
# Schema and per-key docs: buv.algorithms.registry.crossq.
defaults:
  - crossq_schema
  - _self_
