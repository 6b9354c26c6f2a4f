# @package _global_
# experiment=robust with a residual action space (ours; issue 19's levers L4, L7, L9, L18, L19, L31,
# L42 and L51, docs/performance.md, "A policy for every scenario"): the PID of eq. 17 acts on every step
# inside the env and the agent learns a correction to its fin commands, here with CrossQ and the
# full range (L31): the correction may move each fin command anywhere in [-1, 1] where the PID
# is not saturated; the actor's output layer starts at zero, so the untrained policy is the PID
# exactly and learns what to add. The PID inside is not
# the tuned default (tuned on the static target) but the per-loop retune that
# buv.experiments.pid_family chose on the validation stream for Section VII's conditions
# (docs/results/pid_family): surge P and D x1.25, yaw P and D x2 (PIDConfig's 21.6, 44.4, 5.04,
# 9.6). Most of what the preset gains over the tuned PID is that PID's (docs/results.md, Section
# VII). The correction goes onto the PID's sums before their clip: where the PID saturates (far
# from the target) it drives flat out, as the PID does. The correction costs its squared size in
# the training reward, so where it buys nothing it shrinks toward the PID's command (evaluations
# report eq. 7's reward, without the cost). No supervision (the PID is in every action already)
# and random warm-up actions, which here are corrections around the PID. Trained on static and
# line targets, 3 : 1, no random walk (L51): on robust's mixture (1 : 1 : 1) the correction held
# the static target no better than its PID; on the static target alone (L50) it reaches and holds
# it sooner but follows the line worse than its PID; with the random walk back (L52) the static
# target fell back to robust's mixture's.
#   python -m buv.train experiment=residual seed=0
#   python -m buv.eval checkpoint=runs/<date>/<time> controller=both scenarios=all
# Chosen on the training validation stream and a validation evaluation (eval seed 1), never on
# the reported test starts. Its network alone is no controller: buv-export puts the PID in the
# exported graph beside it.
defaults:
  - robust
  - override /algo: crossq   # L31; with DDPG (L22) the full range missed perturbed plants on every seed
  - override /supervision: none

env:
  task:
    target:
      mixture: [3.0, 1.0, 0.0]  # static, line, random_walk (L51; robust's task=mixture, its speeds)
  residual:
    enabled: true
    scale: 1.0              # the correction's range (L31, with CrossQ); with DDPG 0.1 (L19) left the policy
                            # its PID to within a reward point, 1.0 (L22) cost pushes, state noise, perturbed plants
    before_clip: true       # after the clip, the correction held a saturated PID back: reached later
    penalty: 1.0            # 4.0 pulled it too far back (static and perturbed plants below the PID)
    pid:                    # x1.25-r2 of docs/results/pid_family; integral gains the default's
      p_x: 27.0
      d_x: 55.5
      p_r: 10.08
      d_r: 19.2
model:
  zero_actor_output: true   # the untrained correction is 0: best.pt's first candidates are the PID
eval:
  selection: reward         # L42: best.pt by validation success, then reward; fewer steps to the first
                            # reach kept an early, worse correction on one seed of five
