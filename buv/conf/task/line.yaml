# @package env.task
# Section VII-B: the target moves along a straight line at constant speed
# (env.task.target.speed [m/s], direction_min_deg/direction_max_deg; see buv.sim.target.TargetConfig).
target:
  kind: line
