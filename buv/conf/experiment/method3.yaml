# @package _global_
# Table I, method 3: asynchronous (periodic) target updates (eq. 19) only.
# The periods make it a treatment, not a relabelled method 1: with the default's FA=2, FQ=1 and
# tau=0.005 the target actor's time constant is FA/tau = 400 updates against the critic's 200, a
# 2x lag that is nearly method 1's soft update (200 and 200). FA=10 makes the target actor lag the
# critic's target tenfold (2,000 against 200 updates; ~4.5% of the default run's ~44k updates),
# which is the asynchrony eq. 19 names ("FQ < FA"), while the critic's target keeps method 1's
# time constant so that only the asynchrony differs.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /algo: ddpg
  - override /replay: uniform
  - override /exploration: none
  - override /target_update: periodic
  - override /supervision: none

target_update:
  fa: 10   # FA, eq. 19 [actor updates]: target actor time constant FA/tau = 2,000 updates
  fq: 1    # FQ, eq. 19 [critic updates]: the critic's target as in method 1 (1/tau = 200)
