overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=pid
- seed=10
- logger=csv
- resume=runs/levers/../fig7_sac_more/s10_pid
run: runs/fig7_sac_more/s10_pid
why: the same resolved config and seed as these overrides (checked)
