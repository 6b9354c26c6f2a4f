# @package _global_
# Every scenario, shaping off and on: the full robustness table (~1-2 min per controller on a CPU).
#   python -m buv.eval eval=robustness checkpoint=runs/<date>/<time>
scenarios: all
gompertz: both
