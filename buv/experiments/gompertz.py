"""``python -m buv.experiments.gompertz``: the Section VII-A claim that the Gompertz shaping (eq. 21)
makes the fin commands smoother, as an evaluation-only paired study -- each trained policy (one
checkpoint per seed) and the tuned PID with the shaping off and on, on the same episodes.

    python -m buv.experiments.gompertz --checkpoints runs/fig7_ddpg/0 ... --out docs/results/gompertz
    python -m buv.report docs/results/gompertz         # table.md again, from episodes.csv alone

Conditions (``grid``): ``static`` (the paper's four starts, 200 steps; deterministic, so one
episode per start: repeats would be copies), ``static-random`` (``random_starts`` random starts
inside the camera's view, 200 steps) and ``line`` (the target on a straight line, the four starts
x ``episodes`` repeats, 400 steps), each with the shaping off and on. Metrics per episode: the
smoothness of the executed fin commands (``buv.evaluation.command_smoothness``: total variation,
sign reversals of the increments, saturation) and the cost (success, cumulative reward, control
steps of the reached episodes). Outputs and statistics: ``buv.experiments.studies``.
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

__all__ = ["grid", "main"]


def grid(episodes: int = 8, random_starts: int = 64) -> list[Condition]:
    """Each start set with the shaping off, then on (the pairs the comparison takes)."""
    sets = [Condition("static", "static")]
    if random_starts:
        sets.append(Condition("static-random", "static", starts="random", episodes=random_starts))
    sets.append(Condition("line", "line", episodes=episodes))
    return [Condition(c.name, c.scenario, gompertz=g, starts=c.starts, episodes=c.episodes,
                      columns={"start_set": c.starts})
            for c in sets for g in (False, True)]


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    p = study_parser("gompertz", __doc__)
    p.add_argument("--episodes", type=int, default=8, help="repeats per start of the line target (8)")
    p.add_argument("--random-starts", type=int, default=64,
                   help="random starts of static-random (64; 0: leave that condition out)")
    a = p.parse_args(argv)

    def body() -> str:
        if a.episodes < 1 or a.resamples < 1 or a.random_starts < 0:
            raise StudyError("--episodes and --resamples must be >= 1, --random-starts >= 0")
        units = load_policies(a.checkpoints, a.checkpoint_name)
        pid = Unit(pid_controller(PIDConfig(), "pid", units[0].controller.base_env), "pid")
        return run_study(
            "gompertz", grid(a.episodes, a.random_starts), [*units, pid], a.out, a.seed,
            {"kind": "treatment", "factor": "gompertz", "keys": ["condition", "gompertz"],
             "smoothness": True, "resamples": a.resamples, "bootstrap_seed": a.seed},
            config=dict(vars(a)))

    return study_main("gompertz", body)


if __name__ == "__main__":
    sys.exit(main())
