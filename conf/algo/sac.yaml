# Fig. 7 baseline: TanhNormal actor, twin critics, tuned entropy temperature.
name: sac
num_qvalue_nets: 2
