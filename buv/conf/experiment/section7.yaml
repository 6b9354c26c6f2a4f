# @package _global_
# Section VII (Figs. 12-23): the policy that is deployed on a static target, a target on a
# straight line, a random-walk target and under pushes. The paper trains once, on a static target
# without disturbance, and shows that this policy also tracks moving targets and rides out pushes;
# so this preset is the default training, pinned: DDPG + PID supervision + prioritized replay +
# eq. 20's noise + periodic targets, static target, no disturbance. The moving targets, the pushes
# and the Gompertz shaping (eq. 21) are the evaluation's (buv/conf/eval/section7.yaml).
#   python -m buv.train experiment=section7
#   python -m buv.eval eval=section7 checkpoint=runs/<date>/<time>
# To train for the harder scenarios instead: experiment=section7 task=random_walk disturbance=push.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /supervision: pid
  - override /replay: prioritized
  - override /exploration: decay
  - override /target_update: periodic
  - override /task: static
  - override /disturbance: none
