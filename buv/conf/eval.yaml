# python -m buv.eval [eval=<preset>] [key=value ...]
# Evaluates a checkpoint (checkpoint=<run dir | .pt | sweep dir>, or a list), the PID supervisor
# (controller=pid), or both side by side (controller=both; the default when a checkpoint is given)
# on named scenarios. Schema and per-key docs: buv.eval.EvalRunConfig; scenarios:
# buv/experiments/scenarios.py (static, line, random_walk, push, push_line, state_disturbance,
# control_disturbance, perturbed, or all). The default (PID, static) runs in ~15 s on a CPU.
defaults:
  - eval_schema           # buv.eval.EvalRunConfig: types every key below
  - _self_
  - eval: null            # presets in buv/conf/eval/: table3 | fig7 | section7 | robustness
  - override hydra/help: eval   # buv-eval --help: buv/conf/hydra/help/eval.yaml

num_threads: 1
controller: auto          # auto | pid | checkpoint | both
checkpoint: null          # run dir, checkpoints/*.pt, or a sweep dir (all its runs); a list works too
checkpoint_name: best     # best (falls back to last) | last
scenarios: [static]       # a name, a list, or all
gompertz: false           # false | true | both (eq. 21 shaping on the executed frequencies)
episodes: null            # repeats per start; null = the scenario's default
max_steps: null           # episode length [control steps]; null = the scenario's default
seed: 0                   # the fixed-start and test sets' env seeds derive from it (buv.seeding)
test_starts: 64           # held-out random starts per condition (0: none)
hold_min: 0.95            # success needs this hold fraction
device: cpu
plots: true
plot_episode: 0           # the episode whose fin frequencies are plotted
video: false              # true: video_<condition>.mp4, the controllers side by side ([video] extra)
env: {}                   # extra env overrides, e.g. +env.task.lost_time=3.0

hydra:
  run:
    dir: runs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/eval/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
