overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=none
- seed=14
- logger=csv
run: runs/fig7_sac_more/s14_none
why: the same resolved config and seed as these overrides (checked)
