# python -m buv.train [group=option ...] [key=value ...]
# The default: DDPG + PID supervision + prioritized replay + periodic targets on the static task,
# sized to finish in under 10 minutes on 2 CPU cores. Schema and per-key docs: buv/config.py.
defaults:
  - train_schema          # buv.config.TrainConfig: types every key below
  - algo: ddpg            # any module of buv.algorithms.registry (buv-train --help lists them)
  - _self_                # after algo: each algo option brings its schema's defaults
  - supervision: pid      # pid | none
  - replay: prioritized   # prioritized | uniform
  - exploration: decay    # decay | none
  - target_update: periodic  # periodic | soft
  - task: static          # static | line | random_walk | mixture   (-> env.task)
  - disturbance: none     # none | state | control | push | mixed (-> env.disturbance)
  - logger: wandb         # wandb (offline) | csv | tensorboard | none
  - sim: default          # the plant (-> env.sim)
  - experiment: null      # method1 .. method5 (Table I), paper, table2 / fig7 (sweeps), table3, section7, robust
  - override hydra/help: train    # buv-train --help: buv/conf/hydra/help/train.yaml
  - override hydra/launcher: local  # sweeps: local (joblib, 2 at once) | basic | submitit_local | slurm | ray

# Every key's default is its dataclass's, written once there (buv/config.py and the dataclasses it
# reuses): this file picks the groups, takes the torch threads from Slurm, and adds make train's
# one tuned value, below.
# torch threads, set first: the CPUs a Slurm job gets, else 1 (more on a busy 2-core box: MKL ~1000x slower)
num_threads: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,1}}

# make train's tuning over the schema's defaults (which keep eq. 14's one-step target: a run
# recorded before n-step returns existed has no replay.n_steps and must read as one-step):
replay:
  n_steps: 3         # 3-step returns: the kept policy out-collects the PID (docs/performance.md, Levers)

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:  # before Hydra writes anything: a writable run dir, one sweep per sweep dir
    run_dir:
      _target_: buv.training.rundir.RunDirCallback
