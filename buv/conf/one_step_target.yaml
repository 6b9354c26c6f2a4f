# @package _global_
# Eq. 14's one-step TD target, as the paper: the paper-experiment presets (experiment/method1-5,
# fig7, table3, section7, paper) include it over make train's 3-step returns (config.yaml).
replay:
  n_steps: 1
