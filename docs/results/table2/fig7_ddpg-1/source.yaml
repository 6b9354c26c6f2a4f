overrides:
- +fig7_algo=ddpg
- supervision=pid
- seed=1
- experiment=fig7
run: runs/fig7_ddpg/1
why: 'the same resolved config and seed as these overrides (checked); relabelled in
  place on 2026-12-17 when methods 4 and 5 took method 3''s asynchronous target periods:
  this run is the first definition (target_update: periodic, FA=2)'
