overrides:
- experiment=fig7
- +fig7_algo=ddpg
- supervision=pid_per_step
- seed=4
- logger=csv
run: runs/fig7_pid_per_step/4
why: the same resolved config and seed as these overrides (checked)
