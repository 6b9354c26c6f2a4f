# @package _global_
# Fig. 7: DDPG, TD3 and SAC, each with and without PID supervision (eqs. 17-18), over seeds. The
# other tricks are the default's (prioritized replay, periodic target updates); DDPG and TD3 explore
# with eq. 20's noise, SAC through its own sampling (buv/conf/fig7_algo/). A sweep:
#   python -m buv.train -m experiment=fig7                       # 3 x 2 x 3 seeds = 18 runs
#   python -m buv.train -m experiment=fig7 seed=0,1 total_frames=60000   # command line wins
#   python -m buv.report runs/multirun/<date>/<time>             # curves, frames to 90%, speed-up
#   python -m buv.eval eval=fig7 checkpoint=runs/multirun/<date>/<time>
# fig7_algo picks the algorithm together with its exploration (a sweep cannot make exploration
# depend on algo); supervision=pid|none switches eq. 18's mixing.
defaults:
  - /one_step_target  # eq. 14's one-step TD target, as the paper
  - override /replay: prioritized
  - override /target_update: periodic
  - override /logger: csv   # a sweep of many runs: no wandb folders

hydra:
  sweeper:
    params:
      +fig7_algo: ddpg,td3,sac
      supervision: pid,none
      seed: 0,1,2
