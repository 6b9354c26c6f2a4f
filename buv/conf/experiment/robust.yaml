# @package _global_
# One policy for every scenario of Section VII and Table III (ours; the paper trains on a static
# target only, docs/results.md, Section VII): make train's default (DDPG + PID supervision +
# prioritized replay + 3-step returns + periodic targets) trained on a distribution of target
# motions, with an observation that can perceive motion.
#   python -m buv.train experiment=robust seed=0
#   python -m buv.eval checkpoint=runs/<date>/<time> controller=both scenarios=all
# Chosen from the levers measured in docs/performance.md ("A policy for every scenario"), on the
# training validation stream and a validation evaluation (eval seed 1), never on the reported test
# starts: the history is what lets it track a moving target; training disturbances
# (disturbance=mixed) cost more than they bought at this budget, so they are not in the preset.
# best.pt is chosen on validation episodes drawn from this training distribution.
defaults:
  - override /task: mixture       # per episode: static, line or random walk, 0.01-0.05 m/s

env:
  observation:
    history: 3              # the last 3 frames: the relative motion of the target is observable
    previous_action: true   # and the fin command last executed (the fins lag it)
eval:
  validation_starts: 48     # a mixture needs more validation episodes than one static task
