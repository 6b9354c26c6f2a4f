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

import argparse
import logging
import sys

import torch

from buv.control import PIDConfig
from buv.experiments.controllers import pid_controller
from buv.experiments.studies import Condition, StudyError, Unit, load_policies, run_study

__all__ = ["grid", "main"]

log = logging.getLogger("buv.experiments.gompertz")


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
    p = argparse.ArgumentParser(prog="python -m buv.experiments.gompertz", description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoints", nargs="+", required=True,
                   help="trained policies, one per seed: run dirs, .pt files or a sweep dir")
    p.add_argument("--checkpoint-name", default="best", choices=("best", "last"),
                   help="which checkpoint of a run dir (best: best.pt, else last.pt)")
    p.add_argument("--out", required=True, help="output dir (episodes.csv, study.json, table.md)")
    p.add_argument("--episodes", type=int, default=8, help="repeats per start of the line target (8)")
    p.add_argument("--random-starts", type=int, default=64,
                   help="random starts of static-random (64; 0: leave that condition out)")
    p.add_argument("--seed", type=int, default=0, help="eval seed: env seed and bootstrap (0)")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (2000)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        if a.episodes < 1 or a.resamples < 1 or a.random_starts < 0:
            raise StudyError("--episodes and --resamples must be >= 1, --random-starts >= 0")
        units = load_policies(a.checkpoints, a.checkpoint_name)
        pid = Unit(pid_controller(PIDConfig(), "pid", units[0].controller.base_env), "pid")
        table = run_study(
            "gompertz", grid(a.episodes, a.random_starts), [*units, pid], a.out, a.seed,
            {"kind": "treatment", "factor": "gompertz", "keys": ["condition", "gompertz"],
             "smoothness": True, "resamples": a.resamples, "bootstrap_seed": a.seed},
            config=dict(vars(a)))
    except (StudyError, ValueError) as err:
        print(f"gompertz error: {err}", file=sys.stderr)
        return 2
    log.info("%s", table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
