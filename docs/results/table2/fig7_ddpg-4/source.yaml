overrides:
- +fig7_algo=ddpg
- supervision=pid
- seed=4
- experiment=fig7
run: runs/fig7_ddpg/4
why: the same resolved config and seed as these overrides (checked)
