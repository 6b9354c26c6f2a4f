# The default launcher: a sweep (-m) runs its jobs in parallel on this machine (joblib, 2 at a
# time, one torch thread each). Others: hydra/launcher=basic (one after another, in this process),
# submitit_local (a subprocess per job), slurm (a cluster: buv/conf/hydra/launcher/slurm.yaml), ray
# (the [ray] extra).
defaults:
  - joblib

n_jobs: 2   # jobs at once; a 2-core machine fits two single-threaded runs
