# @package _global_
# The paper's training settings (Section V): 2000 epochs x 600 steps of one vehicle, buffer
# 10,000, batch 32, lr 1e-3 for both nets, gamma 0.9; as Algorithm 1, one gradient step inside the
# step loop after every control step (a collector batch of one frame), not an epoch of 600 steps
# and then 600 updates; the schedules' 0.999 decay and 0.01 floors (eqs. 18, 20) with t counting
# training steps as the paper says (one vehicle: a frame is a training step). What that implies:
# PRO_t = 0.999^t falls below 0.01 after ln(0.01)/ln(0.999) = 4,603 steps (under 8 of the 2000
# epochs; the first 4,096 are the warm-up's), so from then on the actor acts alone and the noise
# is at its 0.01 floor; the supervision shapes the first 0.4% of training. Slow on a CPU (~1.2M
# updates, each its own collector call); the default config is the fast one.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper

num_envs: 1
total_frames: 1200000   # 2000 epochs x 600 steps
algo:
  gamma: 0.9
  batch_size: 32         # (lr 1e-3 for both nets: the default)
replay:
  size: 10000
collector:
  frames_per_batch: 1    # Algorithm 1: collect one step, then update (inside the step loop)
  utd_ratio: 1.0         # one gradient step per control step
supervision:
  decay: 0.999
  floor: 0.01
  unit: frames          # t = training steps (eq. 18): one vehicle, so a frame is a step
exploration:
  decay: 0.999
  floor: 0.01
  unit: frames          # t = training steps (eq. 20)
env:
  task:
    max_steps: 600        # an epoch is one 600-step episode
  reward:
    lost_penalty: -10.0   # ~ -1/(1 - gamma) for gamma 0.9
eval:
  interval_frames: 60000  # every 100 epochs
checkpoint:
  interval_frames: 60000
