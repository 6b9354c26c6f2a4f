# @package _global_
# The paper's training settings (Section V): 2000 epochs x 600 steps of one vehicle, buffer
# 10,000, batch 32, lr 1e-3 for both nets, gamma 0.9, one update per step; the schedules' 0.999
# decay and 0.01 floors (eqs. 18, 20) with t counting epochs. Slow on a CPU (~1.2M updates);
# the default config is the fast one.
num_envs: 1
total_frames: 1200000   # 2000 epochs x 600 steps
algo:
  gamma: 0.9
  actor_lr: 1.0e-3
  critic_lr: 1.0e-3
  batch_size: 32
replay:
  size: 10000
collector:
  frames_per_batch: 600  # one epoch per batch
  utd_ratio: 1.0         # one gradient step per control step
supervision:
  decay: 0.999
  floor: 0.01
  unit: episodes
exploration:
  decay: 0.999
  floor: 0.01
  unit: episodes
env:
  task:
    max_steps: 600        # an epoch is one 600-step episode
  reward:
    lost_penalty: -10.0   # ~ -1/(1 - gamma) for gamma 0.9
eval:
  interval_frames: 60000  # every 100 epochs
checkpoint:
  interval_frames: 60000
