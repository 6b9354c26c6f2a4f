"""``python -m buv.experiments.table3``: Table III as an evaluation-only sensitivity study -- the
trained policies (one checkpoint per seed) against three PIDs under state disturbance (noise on
the observed target position) and control disturbance (noise on the executed fin frequencies),
from (800, +-200) mm, over a grid of event schedules and noise levels.

    python -m buv.experiments.table3 --checkpoints runs/fig7_ddpg/0 runs/fig7_ddpg/1 ... \\
        --out docs/results/table3                      # 16 per start, 600 steps, seed 0
    python -m buv.report docs/results/table3           # table.md again, from episodes.csv alone

Grid (``grid``): the undisturbed reference, then state disturbance std {20, 50} mm and control
disturbance std {0.25, 0.5} (fin-frequency units), each on the schedules ``SCHEDULES``: events
starting with probability 0.05 or 0.25 per step and lasting 4 steps, or every step (p = 1,
duration 1: the event clock restarts an event each step). The PIDs (``pids``): the tuned default
``PIDConfig()``, the same gains with a filtered derivative (``d_filter``, default 0.25 s, one
control period: ``a = 0.5``, which cuts the derivative's white-noise variance to ``(1 - a)/(1 + a)
= 1/3``; the strongest filter of {0.05, 0.1, 0.125, 0.25, 0.5} s that still holds the *undisturbed*
far starts with the tuned gains -- 41 control steps instead of 29, success kept -- while 0.5 s
lags the derivative damping (D/P ~ 2 s in both loops) enough to lose the hold: hold fraction 0.46,
no success; chosen on the undisturbed reference only, never on a disturbed condition) and the
untuned prototype gains [4, 0, 4, 15, 0, 20].
Outputs and statistics: ``buv.experiments.studies``.
"""

from __future__ import annotations

import sys

import torch

from buv.control import PIDConfig
from buv.experiments.controllers import pid_controller
from buv.experiments.studies import (
    Condition,
    StudyError,
    Unit,
    load_policies,
    run_study,
    study_main,
    study_parser,
)

__all__ = ["PROTOTYPE_GAINS", "SCHEDULES", "grid", "main", "pids"]


# name -> (probability per control step that an event starts, its duration [control steps])
SCHEDULES = {"p0.05x4": (0.05, 4), "p0.25x4": (0.25, 4), "every": (1.0, 1)}
STATE_STDS_MM = (20.0, 50.0)
CONTROL_STDS = (0.25, 0.5)
PROTOTYPE_GAINS = dict(p_r=4.0, i_r=0.0, d_r=4.0, p_x=15.0, i_x=0.0, d_x=20.0)  # the untuned prototype
D_FILTER = 0.25  # [s] the filtered-derivative PID's tau (module docstring)
BASELINES = ("pid", "pid-dfilter", "pid-prototype")
REFERENCE = "none"  # the undisturbed condition's name


def grid(schedules=tuple(SCHEDULES), state_stds=STATE_STDS_MM, control_stds=CONTROL_STDS,
         episodes: int = 16, max_steps: int = 600) -> list[Condition]:
    """The reference and the disturbed conditions, ``episodes`` repeats of each far start."""
    def cond(name, scenario, overrides, **cols):
        return Condition(name, scenario, overrides, episodes=episodes, max_steps=max_steps,
                         columns=cols)

    out = [cond(REFERENCE, "state_disturbance", {"disturbance.state.enabled": False},
                disturbance="none", schedule="", prob=0.0, duration=0, std=0.0)]
    for kind, scenario, stds, key in (("state", "state_disturbance", state_stds, "std_mm"),
                                      ("control", "control_disturbance", control_stds, "std")):
        for std in stds:
            for s in schedules:
                if s not in SCHEDULES:
                    raise StudyError(f"schedule {s!r}; one of {list(SCHEDULES)}")
                p, dur = SCHEDULES[s]
                out.append(cond(f"{kind} {s} std {std:g}", scenario,
                                {f"disturbance.{kind}.prob": p, f"disturbance.{kind}.duration": dur,
                                 f"disturbance.{kind}.{key}": float(std)},
                                disturbance=kind, schedule=s, prob=p, duration=dur, std=float(std)))
    return out


def pids(d_filter: float = D_FILTER, base_env=None) -> list[Unit]:
    """The three PID baselines (``BASELINES``), each its own group, in the env config ``base_env``."""
    cfgs = (PIDConfig(), PIDConfig(d_filter=d_filter), PIDConfig(**PROTOTYPE_GAINS))
    return [Unit(pid_controller(c, label, base_env), label) for c, label in zip(cfgs, BASELINES, strict=True)]


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    p = study_parser("table3", __doc__)
    p.add_argument("--episodes", type=int, default=16,
                   help="repeats per start (2 starts) (16: a batch of 32 costs what one of 16 does)")
    p.add_argument("--max-steps", type=int, default=600, help="episode length [control steps] (600)")
    p.add_argument("--schedules", nargs="+", default=list(SCHEDULES), choices=list(SCHEDULES),
                   help="event schedules (all)")
    p.add_argument("--state-std", nargs="*", type=float, default=list(STATE_STDS_MM),
                   help="state-disturbance stds [mm] (20 50)")
    p.add_argument("--control-std", nargs="*", type=float, default=list(CONTROL_STDS),
                   help="control-disturbance stds [fin-frequency units] (0.25 0.5)")
    p.add_argument("--d-filter", type=float, default=D_FILTER,
                   help=f"tau [s] of the filtered-derivative PID ({D_FILTER})")
    a = p.parse_args(argv)

    def body() -> str:
        for key in ("episodes", "max_steps", "resamples"):
            if getattr(a, key) < 1:
                raise StudyError(f"--{key.replace('_', '-')}={getattr(a, key)}: must be >= 1")
        PIDConfig(d_filter=a.d_filter).validate()
        units = load_policies(a.checkpoints, a.checkpoint_name)
        conditions = grid(a.schedules, a.state_std, a.control_std, a.episodes, a.max_steps)
        return run_study(
            "table3", conditions, units + pids(a.d_filter, units[0].controller.base_env), a.out,
            a.seed, {"kind": "policy_vs_baselines", "baselines": list(BASELINES),
                     "reference": REFERENCE, "keys": ["condition"], "resamples": a.resamples,
                     "bootstrap_seed": a.seed},
            config=dict(vars(a)))

    return study_main("table3", body)


if __name__ == "__main__":
    sys.exit(main())
