# Eqs. 17-18: execute the PID supervisor's action with probability PRO_t = PRO_0 decay^t.
# Gains: the `pid` section (buv.control.PIDConfig). Schedule: buv.policy.SupervisionConfig's
# default, 0.99997 per frame (far slower than eq. 18's 0.999 per step: pid_per_step.yaml).
enabled: true
