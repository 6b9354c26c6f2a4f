overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=none
- seed=6
- logger=csv
run: runs/fig7_sac_more/s6_none
why: the same resolved config and seed as these overrides (checked)
