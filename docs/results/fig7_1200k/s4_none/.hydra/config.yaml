num_threads: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,1}}
seed: 4
total_frames: 1200000
num_envs: 16
device: cpu
resume: null
algo:
  name: ddpg
  gamma: 0.98
  actor_lr: 0.001
  critic_lr: 0.001
  batch_size: 128
  loss_function: l2
  max_grad_norm: null
  lr_schedule: constant
  lr_final: 0.1
model:
  obs_dim: 6
  action_dim: 2
  actor_hidden:
  - 200
  - 200
  - 10
  critic_embed: 200
  critic_hidden:
  - 200
  - 10
  scale_mapping: biased_softplus_1.0
  scale_lb: 0.0001
  batch_norm_momentum: 0.01
  zero_actor_output: false
target_update:
  kind: periodic
  tau: 0.005
  fa: 2
  fq: 1
exploration:
  kind: decay
  c0: 0.3
  decay: 0.99999
  floor: 0.1
  unit: frames
supervision:
  enabled: false
  pro0: 0.0
  decay: 0.99997
  floor: 0.01
  unit: frames
  aux_weight: 0.0
pid:
  p_r: 5.04
  i_r: 0.04
  d_r: 9.6
  p_x: 21.6
  i_x: 0.2
  d_x: 44.4
  rho_r1: 1.0
  rho_r2: 1.0
  rho_x1: 1.0
  rho_x2: 1.0
  int_limit_r: 1.0
  int_limit_x: 0.5
  d_filter: 0.0
replay:
  kind: prioritized
  size: 100000
  alpha: 0.6
  beta: 0.4
  eps: 1.0e-06
  n_steps: 1
collector:
  frames_per_batch: 256
  init_frames: 4096
  init_policy: auto
  utd_ratio: 0.25
eval:
  enabled: true
  interval_frames: 5000
  validation_starts: 16
  hold_min: 0.95
  pid_baseline: true
logger:
  backend: csv
  mode: offline
  project: buv
  entity: null
  group: null
  tags: []
  job_type: train
  name: null
  interval_frames: 2048
  progress_bar: true
checkpoint:
  enabled: true
  interval_frames: 20000
  interval_seconds: 120.0
env:
  sim:
    vehicle:
      mass: 8.0
      inertia_z: 0.2
      x_udot: -0.64
      y_vdot: -6.9
      n_rdot: -0.1
      x_u: -1.0
      y_v: -4.0
      n_r: -0.02
      x_uu: -12.0
      y_vv: -40.0
      n_rr: -0.3
      fin_offset: 0.13
      k_f: 0.2
      k_a: 0.0
      fin_lag: 0.5
    randomization:
      enabled: false
      k_f: 0.3
      damping: 0.3
      added_mass: 0.2
      fin_lag_min: 0.3
      fin_lag_max: 0.8
      fin_mismatch: 0.1
    camera:
      min_range: 0.1
      max_range: 1.5
      half_angle_deg: 50.0
    physics_dt: 0.05
    control_dt: 0.25
    compile: false
  task:
    target:
      kind: static
      speed: 0.03
      speed_min: null
      mixture:
      - 1.0
      - 1.0
      - 1.0
      direction_min_deg: -180.0
      direction_max_deg: 180.0
      walk_std: 0.02
      walk_tau: 5.0
      max_speed: 0.08
    start:
      mode: random
      fixed_mm:
      - - 300.0
        - 200.0
      - - 300.0
        - -200.0
      - - 800.0
        - 200.0
      - - 800.0
        - -200.0
      heading: 3.141592653589793
      heading_jitter: 0.3
      x_min: 0.2
      x_max: 1.0
      y_min: -0.3
      y_max: 0.3
    workspace_center_mm:
    - 400.0
    - 0.0
    tolerance_mm: 15.0
    max_steps: 200
    lost_time: 2.0
  observation:
    scale:
    - 0.4
    - 0.3
    - 0.8
    - 0.15
    - 0.4
    previous_action: false
    history: 1
  reward:
    r0: 1.0
    rho1: 0.5
    rho2: 2.0
    rho3:
    - 1.0
    - 1.0
    lost_penalty: -50.0
    train_rho2: 0.0
  shaping:
    gompertz: false
    k: 0.0577
    a: 1.5974
    b: 5.0
    quantum: 0.1
  disturbance:
    state:
      enabled: false
      prob: 0.05
      duration: 4
      std_mm: 50.0
      episode_prob: 1.0
      gain_min: 1.0
    control:
      enabled: false
      prob: 0.05
      duration: 4
      std: 0.5
      episode_prob: 1.0
      gain_min: 1.0
    push:
      enabled: false
      prob: 0.02
      duration: 2
      force: 1.0
      moment: 0.1
      episode_prob: 1.0
      gain_min: 1.0
  residual:
    enabled: false
    scale: 1.0
    before_clip: false
    penalty: 0.0
    pid:
      p_r: 5.04
      i_r: 0.04
      d_r: 9.6
      p_x: 21.6
      i_x: 0.2
      d_x: 44.4
      rho_r1: 1.0
      rho_r2: 1.0
      rho_x1: 1.0
      rho_x2: 1.0
      int_limit_r: 1.0
      int_limit_x: 0.5
      d_filter: 0.0
