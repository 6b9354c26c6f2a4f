# Eqs. 17-18: execute the PID supervisor's action with probability PRO_t = PRO_0 decay^t.
# Gains: the `pid` section (buv.control.PIDConfig). Schedule: buv.policy.SupervisionConfig.
enabled: true
