# buv-eval --help (python -m buv.eval --help): what it evaluates, on what, and what it writes.
# Every key is typed and documented in buv.eval.EvalRunConfig; Hydra's own flags: --hydra-help.
app_name: buv-eval
header: ""
footer: ""
template: |-
  buv-eval: evaluate a trained policy, the PID supervisor, or both side by side on the same
  episodes, on named scenarios (Section VII, Table III). Same as python -m buv.eval.

    buv-eval                                            the PID on the static target
    buv-eval checkpoint=runs/<date>/<time>              its best.pt against the PID (controller=both)
    buv-eval checkpoint=<run> eval=section7             Section VII's four scenarios, eq. 21's shaping on
    buv-eval -m checkpoint=<run> seed=0,1               one evaluation per seed -> runs/eval/multirun/

  What:
    controller=auto | pid | checkpoint | both   auto: both when a checkpoint is given, else pid
    checkpoint=<run dir | .pt | sweep dir>  a list works too: [runA,runB] (a sweep dir: all its runs)
    checkpoint_name=best | last              best.pt (falls back to last.pt), or last.pt
    pid.<gain>=...                           the PID baseline's gains (eq. 17; buv/control/pid.py)
  On what:
    scenarios=static | line | random_walk | push | push_line | state_disturbance
              | control_disturbance | perturbed | all      a name or a list (buv/experiments/scenarios.py)
    eval=table3 | fig7 | section7 | robustness    presets (buv/conf/eval/)
    gompertz=false | true | both             eq. 21's shaping of the executed fin command
    test_starts=64                           held-out random starts per condition (0: none)
    episodes, max_steps                      repeats per start, episode length (default: the scenario's)
    seed=0                                   the fixed-start and test sets derive from it (buv/seeding.py)
    +env.<key>=...                           any env key on top, e.g. +env.task.lost_time=3.0
  Writes (runs/eval/<date>/<time>/, hydra.run.dir=<dir> to choose):
    metrics.json, metrics.csv, summary.md    every condition x controller: success (Wilson CI),
                                             reached / never reached, control steps, reward, hold
    *.png (plots=true), video_<condition>.mp4 (video=true, the [video] extra)

  Every key: buv/eval.py (EvalRunConfig); a wrong key or value fails before any episode runs.
    buv-eval --cfg job                       the composed config of this command line
