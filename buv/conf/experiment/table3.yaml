# @package _global_
# Table III / Figs. 8-9: train the actor that is then put against the PID under state and control
# disturbance from (800, +-200) mm. The paper's actor is trained without disturbance (they are a
# test of robustness), so this is the default training, pinned here: DDPG + PID supervision +
# prioritized replay + eq. 20's noise + periodic targets, static target, no disturbance.
#   python -m buv.train experiment=table3                        # one run, ~6 min on 2 CPU cores
#   python -m buv.train -m experiment=table3 seed=0,1,2          # over seeds
#   python -m buv.eval eval=table3 checkpoint=runs/<date>/<time> # Table III, Figs. 8-9
# For an actor trained under the disturbance as well, add disturbance=state (or control).
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /supervision: pid
  - override /replay: prioritized
  - override /exploration: decay
  - override /target_update: periodic
  - override /task: static
  - override /disturbance: none
