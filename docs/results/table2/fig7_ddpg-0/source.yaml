overrides:
- +fig7_algo=ddpg
- supervision=pid
- seed=0
- experiment=fig7
run: runs/fig7_ddpg/0
why: the same resolved config and seed as these overrides (checked)
