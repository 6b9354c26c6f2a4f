# Fig. 7 baseline: twin critics, delayed actor, target-policy smoothing.
name: td3
num_qvalue_nets: 2
policy_delay: 2
