# @package env.task
# A training distribution (ours): each vehicle's episode draws its target's motion -- static, line or
# random walk, weights in target.mixture -- and, for the moving ones, a speed uniform in
# [target.speed_min, target.speed] (see buv.sim.target.TargetConfig). Evaluation scenarios set
# their own motion (buv.experiments.scenarios), so this never leaks into a reported number.
target:
  kind: mixture
  mixture: [1.0, 1.0, 1.0]  # static, line, random_walk
  speed_min: 0.01
  speed: 0.05
