overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=none
- seed=13
- logger=csv
run: runs/fig7_sac_more/s13_none
why: the same resolved config and seed as these overrides (checked)
