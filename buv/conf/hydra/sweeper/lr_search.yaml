# A hyper-parameter search with Optuna (the [optuna] extra: pip install 'buv[optuna]'):
#   buv-train -m hydra/sweeper=lr_search                        # 16 trials, 2 at a time (local launcher)
#   buv-train -m hydra/sweeper=lr_search hydra.sweeper.n_trials=40 hydra/launcher=slurm
# Optuna maximises what buv.train's main returns: the success rate of the run's final deterministic
# evaluation. Results: <sweep dir>/optimization_results.yaml (best_params, best_value).
defaults:
  - optuna

direction: maximize
study_name: buv-lr-search
n_trials: 16          # trials in all
n_jobs: 2             # trials per batch handed to the launcher
sampler:
  seed: 0             # TPE's own stream: the same search proposes the same trials
params:               # Optuna's search-space grammar; every key is a training key (buv/config.py)
  algo.actor_lr: tag(log, interval(1e-4, 3e-3))
  algo.critic_lr: tag(log, interval(1e-4, 3e-3))
  algo.gamma: choice(0.95, 0.98, 0.99)
