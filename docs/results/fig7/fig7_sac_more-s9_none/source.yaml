overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=none
- seed=9
- logger=csv
run: runs/fig7_sac_more/s9_none
why: the same resolved config and seed as these overrides (checked)
