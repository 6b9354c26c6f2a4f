# Fig. 7 baseline: TanhNormal actor, twin critics, tuned entropy temperature.
# Schema and per-key docs: buv.algorithms.registry.sac.
defaults:
  - sac_schema
  - _self_
