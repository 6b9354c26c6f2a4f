# @package env.task
# Section VII-C: the target's velocity is an Ornstein-Uhlenbeck random walk
# (env.task.target.speed, walk_std, walk_tau, max_speed; see buv.sim.target.TargetConfig).
target:
  kind: random_walk
