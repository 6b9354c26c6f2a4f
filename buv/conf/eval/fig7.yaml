# @package _global_
# Fig. 7: paths from (300, +-200) mm and total reward / control steps of DDPG, TD3 and SAC with
# and without supervision (checkpoint=<the fig7 sweep dir>: every run in it), plus the PID.
#   python -m buv.eval eval=fig7 checkpoint=runs/multirun/<date>/<time>
controller: both
scenarios: [static]
env:
  task.start.fixed_mm: [[300.0, 200.0], [300.0, -200.0]]
