"""``python -m buv.experiments.pid_family``: the PID of eq. 17 with its P and D gains scaled per
loop, every set against the tuned PID on Section VII's conditions -- a PID tuned for the moving
targets, found on the validation stream.

    python -m buv.experiments.pid_family --factors 1 1.25 1.5 2 --out runs/pid_family
    python -m buv.report runs/pid_family          # table.md again, from episodes.csv.gz alone

The tuned PID (``PIDConfig()``) is the grid-search winner on the static target from the paper's
four starts (``buv.experiments.tune_pid``, docs/model.md). Here every pair (kx, kr) of
``--factors`` gives a set with the surge loop's P and D times kx and the yaw loop's times kr (the
integral gains kept); each runs on the unshaped conditions of ``buv.experiments.section7`` (every
scenario of ``--scenarios``, ``--random-starts`` random starts each), all on the same episodes.
The table (``buv.experiments.studies``' ``gain_family``) has each set's reward minus the tuned
PID's per condition and whether it meets issue 19's goal against it on every condition; of those
that do, the chosen set is the one whose worst reward difference is largest.

The eval seed defaults to 1, the validation stream: a PID chosen here is then tested on the
held-out starts of eval seed 0 (``buv.experiments.section7 --stiffness kx --yaw-stiffness kr``),
never chosen on them.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import sys

import torch

from buv.control import PIDConfig
from buv.experiments.controllers import pid_controller
from buv.experiments.scenarios import ScenarioError
from buv.experiments.section7 import STIFF_GAINS, grid
from buv.experiments.studies import StudyError, Unit, run_study, study_main

__all__ = ["family", "label", "main"]

BASELINE = "pid"  # the tuned PID: factors (1, 1)


def label(kx: float, kr: float) -> str:
    return BASELINE if kx == kr == 1 else f"x{kx:g}-r{kr:g}"


def family(factors: list[float]) -> list[Unit]:
    """One PID unit per (kx, kr) in ``factors`` x ``factors``, the tuned one (1, 1) first."""
    tuned = PIDConfig()
    pairs = sorted(itertools.product(factors, factors), key=lambda p: p != (1, 1))
    units = []
    for kx, kr in pairs:
        k = {"x": kx, "r": kr}
        cfg = dataclasses.replace(tuned, **{g: k[loop] * getattr(tuned, g)
                                            for loop, gains in STIFF_GAINS.items() for g in gains})
        units.append(Unit(pid_controller(cfg, label(kx, kr)), label(kx, kr)))
    return units


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    p = argparse.ArgumentParser(prog="python -m buv.experiments.pid_family",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--factors", type=float, nargs="+", required=True,
                   help="the P and D factors of each loop, finite and > 0; 1 (the tuned PID) "
                        "must be one of them")
    p.add_argument("--out", required=True,
                   help="output dir (episodes.csv.gz: one row per set and episode, gzipped; "
                        "study.json, table.md)")
    p.add_argument("--seed", type=int, default=1, help="eval seed (1: the validation stream)")
    p.add_argument("--random-starts", type=int, default=64, help="random starts per condition (64)")
    p.add_argument("--scenarios", nargs="+", default=["all"], help="scenarios (all)")
    a = p.parse_args(argv)

    def body() -> str:
        bad = [f for f in a.factors if not (math.isfinite(f) and f > 0)]
        if bad or 1 not in a.factors:
            raise StudyError(f"--factors={a.factors}: finite numbers > 0, one of them 1 (the "
                             "tuned PID)")
        if a.random_starts < 1:
            raise StudyError(f"--random-starts={a.random_starts}: must be >= 1")
        try:
            conditions = grid(a.random_starts, False, a.scenarios)
        except ScenarioError as err:
            raise StudyError(str(err)) from err
        factors = sorted(set(a.factors))
        return run_study("pid_family", conditions, family(factors), a.out, a.seed,
                         {"kind": "gain_family", "baselines": [BASELINE], "keys": ["condition"]},
                         config={**vars(a), "factors": factors}, compress=True)

    return study_main("pid_family", body)


if __name__ == "__main__":
    sys.exit(main())
