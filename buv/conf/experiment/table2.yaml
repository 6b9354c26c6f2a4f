# @package _global_
# Table I / Table II (and Fig. 6): the five training methods (buv/conf/experiment/method1..5.yaml,
# which switch prioritized replay, exploration noise, periodic targets and PID supervision), over
# seeds, all with DDPG. A sweep:
#   python -m buv.train -m experiment=table2                      # 5 methods x 3 seeds = 15 runs
#   python -m buv.train -m experiment=table2 seed=0,1 total_frames=60000  # command line wins
#   python -m buv.report runs/multirun/<date>/<time>              # report.md = Table II
# table2_method wraps each method preset so that it can be swept while experiment=table2 is set.
defaults:
  - override /logger: csv   # a sweep of many runs: no wandb folders

hydra:
  sweeper:
    params:
      +table2_method: method1,method2,method3,method4,method5
      seed: 0,1,2
