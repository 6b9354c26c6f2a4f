"""``python -m buv.experiments.section7``: Section VII (and Table III's disturbances) as an
evaluation-only study -- the trained policies (one checkpoint per seed) against the tuned PID on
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

Besides the policy-minus-PID table of every study (``buv.experiments.studies``), the report has the
goal of issue 19 per policy seed (``seed_goal``): in each condition the policy's mean cumulative
reward at least the PID's and its success rate not below the PID's, on the line target success from
at least 80% of the starts, and on the random walk a mean tracking error (from the first reach on)
below the PID's.
"""

from __future__ import annotations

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

__all__ = ["GOMPERTZ_SCENARIOS", "grid", "main"]

GOMPERTZ_SCENARIOS = ("static", "line", "random_walk", "push_line")  # buv/conf/eval/section7.yaml's
BASELINE = "pid"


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


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    p = study_parser("section7", __doc__)
    p.add_argument("--random-starts", type=int, default=64,
                   help="held-out random starts per condition (64)")
    p.add_argument("--no-gompertz", action="store_true",
                   help="leave out the shaped (eq. 21) conditions")
    p.add_argument("--scenarios", nargs="+", default=["all"],
                   help=f"scenarios (all: {', '.join(SCENARIOS)})")
    a = p.parse_args(argv)

    def body() -> str:
        if a.random_starts < 1 or a.resamples < 1:
            raise StudyError("--random-starts and --resamples must be >= 1")
        try:
            conditions = grid(a.random_starts, not a.no_gompertz, a.scenarios)
        except ScenarioError as err:
            raise StudyError(str(err)) from err
        units = load_policies(a.checkpoints, a.checkpoint_name)
        pid = Unit(pid_controller(PIDConfig(), BASELINE, units[0].controller.base_env), BASELINE)
        return run_study(
            "section7", conditions, [*units, pid], a.out, a.seed,
            {"kind": "policy_vs_baselines", "baselines": [BASELINE], "keys": ["condition"],
             "resamples": a.resamples, "bootstrap_seed": a.seed, "seed_goal": True},
            config=dict(vars(a)))

    return study_main("section7", body)


if __name__ == "__main__":
    sys.exit(main())
