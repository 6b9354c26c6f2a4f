overrides:
- experiment=fig7
- +fig7_algo=sac
- supervision=none
- seed=5
- logger=csv
- resume=runs/levers/../fig7_sac_more/s5_none
run: runs/fig7_sac_more/s5_none
why: the same resolved config and seed as these overrides (checked)
