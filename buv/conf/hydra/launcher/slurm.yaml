# A sweep on a Slurm cluster, one job per run (submitit, shipped with buv):
#   buv-train -m hydra/launcher=slurm hydra.launcher.partition=<partition> seed=0,1,2,3,4 algo=ddpg,td3
# Every key of hydra_submitit_launcher's SlurmQueueConf can be overridden the same way
# (hydra.launcher.account=..., hydra.launcher.gpus_per_node=1 with device=cuda, ...).
# Job logs: <sweep dir>/.submitit/<job id>/; the runs themselves: <sweep dir>/<job number>/.
defaults:
  - submitit_slurm

partition: null        # null: the cluster's default partition
timeout_min: 60        # [min] wall time per job; the default run takes ~5-10 min on 2 cores
cpus_per_task: 2       # -> torch threads: num_threads follows SLURM_CPUS_PER_TASK (buv/conf/config.yaml)
mem_gb: 4              # the default run's replay buffer and simulator need < 2 GB
tasks_per_node: 1
nodes: 1
array_parallelism: 64  # jobs of the array running at once
signal_delay_s: 120    # Slurm's warning before the time limit
