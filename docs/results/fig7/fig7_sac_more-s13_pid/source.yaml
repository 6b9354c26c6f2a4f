overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=pid
- seed=13
- logger=csv
run: runs/fig7_sac_more/s13_pid
why: the same resolved config and seed as these overrides (checked)
