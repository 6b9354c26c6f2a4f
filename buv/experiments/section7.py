"""``python -m buv.experiments.section7``: Section VII (and Table III's disturbances) as an
evaluation-only study -- the trained policies (one checkpoint per seed) against two PIDs on
every evaluation scenario, from held-out random starts, with the Gompertz shaping off and, for the
scenarios of ``eval=section7``, on.

    python -m buv.experiments.section7 --checkpoints runs/robust/0 ... --out docs/results/section7/robust
    python -m buv.report docs/results/section7/robust     # table.md again, from episodes.csv alone

Conditions (``grid``): each scenario of ``buv.experiments.scenarios`` (static, line, random_walk,
push, push_line, state_disturbance, control_disturbance, perturbed) on ``random_starts`` random
starts inside the camera's view (64), each of the scenario's own length (400 steps for the moving
targets); then static, line, random_walk and push_line with the shaping of eq. 21 on
(``<name>-gompertz``: what the paper deploys). The starts come from the study's eval seed, never
from a training run's validation stream (``best.pt`` was chosen there), so they are held out.

The PIDs (``pids``): ``pid``, the tuned default ``PIDConfig()`` (the grid-search winner on the
static target, docs/model.md), and ``pid-stiff``, the same gains with the P and D terms of both
loops times ``STIFFNESS`` (1.5; the integral gains unchanged). The tuned PID is tuned for a static
target; the stiffer one is what a control engineer would try first on a moving one, so a policy's
gain over ``pid`` alone can be a gain any stiffer PID gets. 1.5 was chosen on the validation
stream (eval seed 1) from P and D times {0.75, 1, 1.5, 2, 3, 4}, never on the reported test starts
of eval seed 0 (the figures: docs/performance.md, "The PID itself, stiffer"). ``--yaw-stiffness``
gives the yaw loop its own factor (``buv.experiments.pid_family`` searches such pairs).

Besides the policy-minus-PID table of every study (``buv.experiments.studies``), the report has the
goal of issue 19 per policy seed (``seed_goal``), against the tuned ``pid`` (the goal's bar; a
line gives the count against ``pid-stiff``): in each condition without the shaping (the goal is
stated on ``scenarios=all``) the policy's mean cumulative
reward at least the PID's and its success rate not below the PID's, on the line target success from
at least 80% of the starts, and on the random walk a mean tracking error (from the first reach on)
below the PID's.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import torch

from buv.control import PIDConfig
from buv.experiments.controllers import pid_controller
from buv.experiments.scenarios import SCENARIOS, ScenarioError, resolve_scenarios
from buv.experiments.studies import (
    Condition,
    StudyError,
    Unit,
    load_policies,
    run_study,
    study_main,
    study_parser,
)

__all__ = ["BASELINES", "GOMPERTZ_SCENARIOS", "STIFFNESS", "grid", "main", "pids"]

GOMPERTZ_SCENARIOS = ("static", "line", "random_walk", "push_line")  # buv/conf/eval/section7.yaml's
BASELINES = ("pid", "pid-stiff")  # the first is the goal's bar
STIFFNESS = 1.5  # pid-stiff's P and D gains over the tuned ones (module docstring)
STIFF_GAINS = {"x": ("p_x", "d_x"), "r": ("p_r", "d_r")}  # the surge loop's, the yaw loop's


def grid(random_starts: int = 64, gompertz: bool = True,
         scenarios: str | list[str] = "all") -> list[Condition]:
    """Each of ``scenarios`` (default: every one) on ``random_starts`` random starts, then those of
    them that ``eval=section7`` shapes, with the shaping on."""
    names = [s.name for s in resolve_scenarios(scenarios)]
    out = [Condition(name, name, starts="random", episodes=random_starts,
                     columns={"scenario": name}) for name in names]
    if gompertz:
        out += [Condition(f"{name}-gompertz", name, gompertz=True, starts="random",
                          episodes=random_starts, columns={"scenario": name})
                for name in GOMPERTZ_SCENARIOS if name in names]
    return out


def pids(stiffness: float = STIFFNESS, base_env=None, yaw_stiffness: float | None = None
         ) -> list[Unit]:
    """The two PID baselines (``BASELINES``), each its own group, in the env config ``base_env``:
    ``pid-stiff`` has the surge loop's P and D times ``stiffness`` and the yaw loop's times
    ``yaw_stiffness`` (None: ``stiffness`` too)."""
    tuned = PIDConfig()
    factor = {"x": stiffness, "r": stiffness if yaw_stiffness is None else yaw_stiffness}
    stiff = dataclasses.replace(tuned, **{k: factor[loop] * getattr(tuned, k)
                                          for loop, keys in STIFF_GAINS.items() for k in keys})
    return [Unit(pid_controller(c, label, base_env), label)
            for c, label in zip((tuned, stiff), BASELINES, strict=True)]


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    p = study_parser("section7", __doc__)
    p.add_argument("--random-starts", type=int, default=64,
                   help="held-out random starts per condition (64)")
    p.add_argument("--no-gompertz", action="store_true",
                   help="leave out the shaped (eq. 21) conditions")
    p.add_argument("--scenarios", nargs="+", default=["all"],
                   help=f"scenarios (all: {', '.join(SCENARIOS)})")
    p.add_argument("--stiffness", type=float, default=STIFFNESS,
                   help=f"pid-stiff's P and D gains over the tuned PID's, > 0 ({STIFFNESS}); "
                        "with --yaw-stiffness, the surge loop's only")
    p.add_argument("--yaw-stiffness", type=float, default=None,
                   help="pid-stiff's yaw-loop P and D gains over the tuned PID's, > 0 (default: "
                        "--stiffness)")
    a = p.parse_args(argv)

    def body() -> str:
        if a.random_starts < 1 or a.resamples < 1:
            raise StudyError("--random-starts and --resamples must be >= 1")
        for flag, v in (("--stiffness", a.stiffness), ("--yaw-stiffness", a.yaw_stiffness)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise StudyError(f"{flag}={v}: must be a finite number > 0")
        try:
            conditions = grid(a.random_starts, not a.no_gompertz, a.scenarios)
        except ScenarioError as err:
            raise StudyError(str(err)) from err
        units = load_policies(a.checkpoints, a.checkpoint_name)
        return run_study(
            "section7", conditions, [*units, *pids(a.stiffness, units[0].controller.base_env, a.yaw_stiffness)],
            a.out, a.seed,
            {"kind": "policy_vs_baselines", "baselines": list(BASELINES), "keys": ["condition"],
             "resamples": a.resamples, "bootstrap_seed": a.seed, "seed_goal": True},
            config=dict(vars(a)))

    return study_main("section7", body)


if __name__ == "__main__":
    sys.exit(main())
