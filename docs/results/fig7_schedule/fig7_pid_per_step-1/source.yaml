overrides:
- experiment=fig7
- +fig7_algo=ddpg
- supervision=pid_per_step
- seed=1
- logger=csv
- resume=runs/levers/../fig7_pid_per_step/1
run: runs/fig7_pid_per_step/1
why: the same resolved config and seed as these overrides (checked)
