overrides:
- experiment=fig7
- +fig7_algo=td3
- supervision=pid_per_step
- seed=2
- logger=csv
run: runs/fig7_pid_per_step/7
why: the same resolved config and seed as these overrides (checked)
