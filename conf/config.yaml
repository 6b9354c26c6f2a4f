# python -m buv.train [group=option ...] [key=value ...]
# The default: DDPG + PID supervision + prioritized replay + periodic targets on the static task,
# sized to finish in under 10 minutes on 2 CPU cores. Schema and per-key docs: buv/config.py.
defaults:
  - train_schema          # buv.config.TrainConfig: types every key below
  - algo: ddpg            # ddpg | td3 | sac | redq | crossq (buv.algorithms.registry)
  - _self_                # after algo: each algo option brings its schema's defaults
  - supervision: pid      # pid | none
  - replay: prioritized   # prioritized | uniform
  - exploration: decay    # decay | none
  - target_update: periodic  # periodic | soft
  - task: static          # static | line | random_walk   (-> env.task)
  - disturbance: none     # none | state | control | push (-> env.disturbance)
  - logger: wandb         # wandb (offline) | csv | tensorboard | none
  - sim: default          # the plant (-> env.sim)
  - experiment: null      # method1 .. method5 (Table I), paper, table2 / fig7 (sweeps), table3, section7
  - override hydra/help: train    # buv-train --help: conf/hydra/help/train.yaml
  - override hydra/launcher: local  # sweeps: local (joblib, 2 at once) | basic | submitit_local | slurm | ray

# torch threads, set first: the CPUs a Slurm job gets, else 1 (more on a busy 2-core box: MKL ~1000x slower)
num_threads: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,1}}
seed: 0
total_frames: 180000 # [frames] = vehicle control steps; ~5-9 min on 2 busy CPU cores
num_envs: 16         # vehicles simulated together
device: cpu

# Tuned for the default run (see buv/config.py for every key and its default):
algo:
  gamma: 0.98        # eq. 8; a longer horizon than 0.95 values reaching tolerance sooner
replay:
  n_steps: 3         # 3-step returns: the kept policy out-collects the PID (docs/performance.md, Levers)
env:
  reward:
    lost_penalty: -50.0  # ~ -1/(1 - gamma): losing the target must not pay
eval:
  interval_frames: 5000  # K: evaluate the deterministic policy every K frames; best.pt kept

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
