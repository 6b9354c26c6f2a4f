"""Raw results of an experiment, kept in the repo: each run's small outputs and the held-out test of
its kept policy, under ``docs/results/<experiment>/``, so that ``python -m buv.report`` recomputes
every number of ``docs/results.md`` without training.

    python -m buv.experiments.results runs/fig7_ddpg runs/fig7_td3 --out docs/results/fig7
    python -m buv.experiments.results runs/fig7_ddpg --out docs/results/table2 \\
        --where supervision=pid --relabel +table2_method=method4 experiment=table2

For every finished run of the given sweep dirs (a checkpoint, and a ``metrics.csv`` that reached
the run's ``total_frames``; a stopped run is skipped with a warning) this copies ``metrics.csv``
and ``.hydra/{config,overrides}.yaml`` (no checkpoints) into ``<out>/<sweep dir name>-<job>/``
and writes ``test/``: ``buv.eval`` of the run's ``best.pt`` and of the PID on the same starts
(the paper's four fixed starts and ``test_starts`` held-out random ones; never the validation
set that chose ``best.pt``) -- ``metrics.json``, ``episodes.csv`` (one row per episode) and
``summary.md``.

``--where key=value`` keeps the runs whose Hydra overrides contain ``key=value``. ``--relabel``
files the kept runs under other overrides (``seed=`` kept): a run of one experiment that *is* an
arm of another (Fig. 7's DDPG + PID arm is Table II's method 4, the same resolved config and seed,
hence the same run). It is checked, not assumed: the run's resolved config must equal the one the
new overrides compose to (less ``hydra``/``logger`` keys), else the command fails naming the first
key that differs. The source run's path and overrides go to ``source.yaml``. A run filed under its
own overrides is checked the same way: a run of a preset redefined since it was trained (Table
II's methods 4 and 5 before they took method 3's asynchronous target periods) is refused rather
than filed as the new definition; ``--relabel`` it under overrides that do compose to it.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

log = logging.getLogger("buv.results")

COPIED = ("metrics.csv", ".hydra/config.yaml", ".hydra/overrides.yaml")
IGNORED_KEYS = ("hydra", "logger", "num_threads", "device", "resume")  # not what is trained


class ResultsError(ValueError):
    """A bad request (the message names the value and what is allowed)."""


def _unfinished(run: Path) -> str | None:
    """Why ``run`` is not a finished run (None when it is): a checkpoint and a metrics.csv whose
    frames reached the resolved config's ``total_frames`` (a stopped run has both but fewer
    frames, and its curve and best.pt are not the configuration's result)."""
    if not any((run / "checkpoints" / n).is_file() for n in ("best.pt", "last.pt")):
        return "no checkpoint yet"
    cfg = run / ".hydra" / "config.yaml"
    if not cfg.is_file():
        return "no .hydra/config.yaml"
    from buv.report.runs import read_metrics

    total = int(yaml.safe_load(cfg.read_text())["total_frames"])
    frames = read_metrics(run / "metrics.csv").get("frames", np.zeros(0))
    frames = int(np.nanmax(frames)) if np.isfinite(frames).any() else 0
    return None if frames >= total else f"stopped at {frames} of {total} frames (resume it first)"


def finished_runs(sweep_dir: Path) -> list[Path]:
    """The finished run dirs of a sweep (or the dir itself), in job order; the others are skipped
    with a warning saying why."""
    if not sweep_dir.is_dir():
        raise ResultsError(f"sweep dir {str(sweep_dir)!r} does not exist or is not a directory")
    cands = [sweep_dir] if (sweep_dir / "metrics.csv").is_file() else sorted(
        (d for d in sweep_dir.iterdir() if (d / "metrics.csv").is_file()),
        key=lambda d: (not d.name.isdigit(), int(d.name) if d.name.isdigit() else 0, d.name))
    why = {d: _unfinished(d) for d in cands}
    for d, w in why.items():
        if w:
            log.warning("skipping %s: %s", d, w)
    return [d for d in cands if not why[d]]


def _overrides(run: Path) -> list[str]:
    f = run / ".hydra" / "overrides.yaml"
    return [str(o) for o in (yaml.safe_load(f.read_text()) or [])] if f.is_file() else []


def _resolved(cfg) -> dict:
    """A run's config (a dict or a composed DictConfig) through ``buv.config.load_config``, as a
    plain dict less the keys that do not change what is trained."""
    from dataclasses import asdict

    from omegaconf import OmegaConf

    from buv.config import load_config

    node = cfg if OmegaConf.is_config(cfg) else OmegaConf.create(cfg)
    return {k: v for k, v in asdict(load_config(node)).items() if k not in IGNORED_KEYS}


def _first_difference(a, b, path: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = _first_difference(a.get(k), b.get(k), f"{path}.{k}" if path else k)
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} (run) != {b!r} (relabelled)"


def check_relabel(run: Path, overrides: list[str]) -> list[str]:
    """The run's overrides under ``overrides`` (its ``seed=`` kept), after checking that they
    compose to the run's resolved config."""
    from hydra import compose, initialize_config_module

    import buv.config  # noqa: F401  (registers the structured schemas the defaults name)
    from buv.conf import CONFIG_MODULE

    seed = [o for o in _overrides(run) if o.startswith("seed=")]
    new = [*overrides, *seed]
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        composed = compose(config_name="config", overrides=new)
    mine = _resolved(yaml.safe_load((run / ".hydra" / "config.yaml").read_text()))
    theirs = _resolved(composed)
    diff = _first_difference(mine, theirs)
    if diff:
        raise ResultsError(f"--relabel {' '.join(overrides)}: run {run} is not that configuration "
                           f"({diff})")
    return new


def evaluate_on_test(run: Path, out: Path, test_starts: int, seed: int) -> dict:
    """``buv.eval`` of the run's best.pt and of the PID, fixed and held-out starts, into ``out``."""
    from buv.eval import EvalRunConfig, evaluate

    cfg = EvalRunConfig(controller="both", checkpoint=str(run), scenarios=["static"], plots=False,
                        test_starts=test_starts, seed=seed)
    return evaluate(cfg, out)


def collect(sweep_dirs: list[Path], out: Path, where: list[str] | None = None,
            relabel: list[str] | None = None, test_starts: int = 64, seed: int = 0) -> list[Path]:
    """Copy the small outputs of every finished run (``--where``-filtered, ``--relabel``-ed) into
    ``out`` and evaluate its best.pt on the test set; returns the result dirs written."""
    runs = [r for d in sweep_dirs for r in finished_runs(Path(d))]
    runs = [r for r in runs if all(w in _overrides(r) for w in where or [])]
    if not runs:
        raise ResultsError(f"no finished runs (metrics.csv and checkpoints/) under "
                           f"{', '.join(map(str, sweep_dirs))}"
                           + (f" with overrides {where}" if where else ""))
    own = {r: [o for o in _overrides(r) if not o.startswith("seed=")] for r in runs}
    checked = {r: check_relabel(r, relabel if relabel else own[r]) for r in runs}
    new_overrides = checked if relabel else {}
    written = []
    for r in runs:
        dest = out / (f"{r.parent.name}-{r.name}" if r.name.isdigit() else r.name)
        if dest.exists():
            shutil.rmtree(dest)
        for rel in COPIED:
            if (r / rel).is_file():
                (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(r / rel, dest / rel)
        if r in new_overrides:
            (dest / "source.yaml").write_text(yaml.safe_dump(
                {"run": str(r), "overrides": _overrides(r),
                 "why": "the same resolved config and seed as these overrides (checked)"}))
            (dest / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(new_overrides[r]))
        evaluate_on_test(r, dest / "test", test_starts, seed)
        log.info("%s -> %s", r, dest)
        written.append(dest)
    return written


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(prog="python -m buv.experiments.results", description=__doc__.split("\n\n")[0])
    p.add_argument("sweep_dirs", nargs="+", type=Path, help="multirun dirs of python -m buv.train -m (or run dirs)")
    p.add_argument("--out", type=Path, required=True, help="the results dir, e.g. docs/results/fig7")
    p.add_argument("--where", nargs="*", default=[], help="keep runs with these overrides (key=value)")
    p.add_argument("--relabel", nargs="*", default=None,
                   help="file the runs under these overrides (checked against their resolved config)")
    p.add_argument("--test-starts", type=int, default=64, help="held-out random starts per run (64)")
    p.add_argument("--seed", type=int, default=0, help="evaluation seed of buv.eval (0)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if a.test_starts < 1:
        print(f"results error: --test-starts={a.test_starts} is not allowed: an integer >= 1",
              file=sys.stderr)
        return 2
    try:
        written = collect(a.sweep_dirs, a.out, a.where, a.relabel, a.test_starts, a.seed)
    except ResultsError as err:
        print(f"results error: {err}", file=sys.stderr)
        return 2
    log.info("wrote %d runs into %s", len(written), a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
