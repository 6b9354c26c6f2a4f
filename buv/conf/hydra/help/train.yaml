# buv-train --help (python -m buv.train --help): the groups, one line each, and where the keys are
# documented (the algorithms: the registry's, by the resolver buv.algorithms of buv.config).
# Hydra's own flags: --hydra-help. The evaluation-only groups (eval, fig7_algo,
# table2_method) belong to buv-eval and the experiment sweeps, not here.
app_name: buv-train
header: ""
footer: ""
template: |-
  buv-train: train a tracking policy for the BUV (Algorithm 1 with any algorithm of the registry,
  PID supervision, prioritized replay), configured by Hydra. Same as python -m buv.train.

    buv-train [group=option ...] [key=value ...]       one run   -> runs/<date>/<time>/
    buv-train -m algo=ddpg,td3 seed=0,1                a sweep   -> runs/multirun/<date>/<time>/<job>/
    buv-train resume=runs/<date>/<time>                continue a stopped run in its run dir

  Groups (group=option; the default first):
    algo=${buv.algorithms:}the learner and its hyper-parameters (buv/algorithms/registry/)
    supervision=pid | none | pid_per_step    the PID supervisor mixed in at a decaying rate, eqs. 17-19
    replay=prioritized | uniform             the replay buffer (buv/replay/)
    exploration=decay | none                 Gaussian action noise, decaying per episode (eq. 20)
    target_update=periodic | soft | asynchronous   target networks: copies every few updates, or Polyak
    task=static | line | random_walk | mixture   the target's motion (-> env.task, buv/sim/target.py)
    disturbance=none | state | control | push | mixed   disturbances of section VII (-> env.disturbance)
    logger=wandb | csv | tensorboard | none  where metrics go (wandb offline); metrics.csv always
    sim=default                              the plant's parameters (-> env.sim, buv/sim/params.py)
    experiment=method1..method5 | paper | table2 | fig7 | table3 | section7 | robust | residual
                                             the paper's presets; robust: one policy for every
                                             scenario; residual: robust as a correction to the PID
                                             (buv/conf/experiment/, docs/experiments.md)
    hydra/launcher=local | basic | joblib | submitit_local | slurm | ray     where a sweep's jobs run
    hydra/sweeper=basic | lr_search          grid sweep, or an Optuna search (the [optuna] extra)

  Keys: every key is typed, with its unit and default, in buv/config.py (TrainConfig and the
  dataclasses it reuses); a wrong key or value fails before training, naming it.
    buv-train --cfg job                      the composed config of this command line
    buv-train --cfg job --package algo       one group's keys
    buv-train --info defaults                which file each group came from

  Tab completion (bash): eval "$$(buv-train -sc install=bash)". Hydra's flags: buv-train --hydra-help.
