overrides:
- experiment=fig7
- +fig7_algo=ddpg
- supervision=pid_per_step
- seed=3
- logger=csv
run: runs/fig7_pid_per_step/3
why: the same resolved config and seed as these overrides (checked)
