"""The runs of a sweep: where they are, what they were configured with, what they logged.

A run is any folder under the sweep dir holding ``metrics.csv`` (``buv.training.logging``) and
``.hydra/config.yaml``. Runs are grouped by their Hydra overrides less ``seed=`` (and less the
overrides every run shares); without ``overrides.yaml``, by the config keys that differ between
runs; runs that share every override are labelled by those overrides, never "all runs". Runs
whose env configs differ (the task, the plant, the reward: ``env.*``) get a ``task`` label, by
which every table that pools configurations (frames to threshold, the PID baseline) is split. A
run that logged fewer frames than its ``total_frames`` is ``unfinished``; every table says how
many of its runs are. A key that a run's config lacks (an option added after the run) takes its
value from ``defaults`` (``python -m buv.report`` passes the schema's defaults,
``buv.config.schema_defaults``: a new option's default is the behaviour runs had before it), so a
key added since does not split old runs from new ones. The evaluation rows of ``metrics.csv`` are the training loop's ``eval/*``
rows (the validation set of ``buv.evaluation``).
"""

from __future__ import annotations

import csv
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

log = logging.getLogger("buv.report")

IGNORED_OVERRIDE_PREFIXES = ("seed=", "hydra.", "hydra/", "resume=", "logger", "+logger")
IGNORED_CONFIG_PREFIXES = ("seed", "hydra", "resume", "logger", "num_threads", "device")

__all__ = ["ReportError", "Run", "find_runs", "groups_of", "read_metrics", "unfinished_note"]


class ReportError(ValueError):
    """A sweep dir that cannot be reported on (the message says why)."""


@dataclass
class Run:
    path: Path
    config: dict  # dotted keys
    overrides: list[str] | None
    columns: dict[str, np.ndarray]  # metrics.csv, one float array per column
    group: str = ""
    task: str = ""  # the env keys in which this run differs from others of the sweep ("": none)

    @property
    def seed(self):
        return self.config.get("seed")

    @property
    def algo(self) -> str:
        return str(self.config.get("algo.name", "?"))

    @property
    def supervised(self) -> bool | None:
        v = self.config.get("supervision.enabled")
        return None if v is None else bool(v)

    @property
    def frames_done(self) -> float:
        """The last frame count ``metrics.csv`` logged."""
        f = self.col("frames")
        f = f[np.isfinite(f)]
        return float(f.max()) if f.size else 0.0

    @property
    def finished(self) -> bool:
        """Whether the run collected its ``total_frames`` (a stopped run has not)."""
        total = self.config.get("total_frames")
        return total is None or self.frames_done >= float(total)

    @property
    def status(self) -> str:
        return "finished" if self.finished else (
            f"unfinished ({self.frames_done:.0f} of {self.config.get('total_frames')} frames)")

    def col(self, name: str) -> np.ndarray:
        n = len(next(iter(self.columns.values()))) if self.columns else 0
        return self.columns.get(name, np.full(n, np.nan))

    def evals(self) -> dict[str, np.ndarray]:
        """The evaluation rows: ``frames``, ``wall_time`` (interpolated) and every ``eval/*``."""
        rows = np.isfinite(self.col("eval/success_rate"))
        frames = self.col("frames")[rows]
        out = {k: v[rows] for k, v in self.columns.items() if k.startswith("eval/")}
        out["frames"] = frames
        out["wall_time"] = self.wall_time_at(frames)
        return out

    def wall_time_at(self, frames: np.ndarray) -> np.ndarray:
        """``perf/wall_time`` at ``frames``, linearly interpolated between the training log rows
        (0 s at 0 frames); NaN if the run logged no wall time."""
        w, f = self.col("perf/wall_time"), self.col("frames")
        ok = np.isfinite(w) & np.isfinite(f)
        if not ok.any():
            return np.full(frames.shape, np.nan)
        fx = np.concatenate(([0.0], f[ok]))
        wx = np.concatenate(([0.0], w[ok]))
        order = np.argsort(fx, kind="stable")
        fx, wx = fx[order], wx[order]
        out = np.interp(frames, fx, wx)
        beyond = frames > fx[-1]  # past the last log row: extrapolate at the run's mean rate
        if beyond.any() and fx[-1] > 0:
            out[beyond] = frames[beyond] * wx[-1] / fx[-1]
        return out

    def held_out(self) -> dict[str, dict] | None:
        """The held-out test of the run's kept policy, if ``buv.experiments.results`` wrote one
        (``test/metrics.json``): ``{"policy"|"pid": {"starts"|"test": buv.evaluation.summarize
        dict (fixed starts with ``per_start``)}}`` of the ``static`` condition."""
        f = self.path / "test" / "metrics.json"
        if not f.is_file():
            return None
        cond = json.loads(f.read_text())["conditions"]["static"]
        labels = list(cond["starts"])
        policy = [lb for lb in labels if lb != "pid"]
        if len(policy) != 1 or "pid" not in labels:
            raise ReportError(f"{f}: expected the run's policy and the PID, found {labels}")
        return {name: {s: cond[s][lb] for s in ("starts", "test")}
                for name, lb in (("policy", policy[0]), ("pid", "pid"))}

    def pid(self) -> dict[str, float]:
        """The PID baseline's ``pid/*`` row (logged once per run), if any."""
        rows = np.flatnonzero(np.isfinite(self.col("pid/success_rate")))
        if not rows.size:
            return {}
        return {k: float(v[rows[0]]) for k, v in self.columns.items() if k.startswith("pid/")}


def read_metrics(path: Path) -> dict[str, np.ndarray]:
    """A ``metrics.csv`` (``buv.training.logging``) as one float array per column; an empty or
    non-numeric cell is NaN (each row carries only the keys logged at its frame)."""
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            return {}
        rows = list(reader)

    def num(s: str) -> float:
        try:
            return float(s) if s != "" else float("nan")
        except ValueError:
            return float("nan")

    return {h: np.array([num(r[i]) if i < len(r) else float("nan") for r in rows], dtype=float)
            for i, h in enumerate(header)}


def _dotted(cfg: dict) -> dict:
    """A nested config -> one flat dict of dotted keys (pandas' ``json_normalize``)."""
    import pandas as pd

    return pd.json_normalize(cfg, sep=".").to_dict(orient="records")[0] if cfg else {}


def find_runs(sweep_dir: str | Path, defaults: dict | None = None) -> list[Run]:
    """Every run under ``sweep_dir`` (the dir itself if it is a run) with evaluation rows, sorted
    by path (job order), grouped (``Run.group``); ``defaults`` (a nested config) fills the keys a
    run's config lacks."""
    filler = _dotted(defaults or {})
    root = Path(sweep_dir).expanduser()
    if not root.is_dir():
        raise ReportError(f"sweep dir {str(sweep_dir)!r} does not exist or is not a directory")
    cands = [root] if (root / "metrics.csv").is_file() else []
    cands += sorted({p.parent for p in root.rglob("metrics.csv") if p.parent != root},
                    key=lambda p: [int(s) if s.isdigit() else s for s in p.relative_to(root).parts])
    runs = []
    for d in cands:
        cfg_file = d / ".hydra" / "config.yaml"
        if not cfg_file.is_file():
            log.warning("skipping %s: metrics.csv without .hydra/config.yaml", d)
            continue
        cfg = yaml.safe_load(cfg_file.read_text()) or {}
        ov_file = d / ".hydra" / "overrides.yaml"
        overrides = yaml.safe_load(ov_file.read_text()) if ov_file.is_file() else None
        runs.append(Run(d, {**filler, **_dotted(cfg)}, [str(o) for o in overrides or []]
                        if overrides is not None else None, read_metrics(d / "metrics.csv")))
    if not runs:
        raise ReportError(
            f"no runs found under {root}: expected run dirs holding metrics.csv and "
            ".hydra/config.yaml (the sweep dir of `python -m buv.train -m ...`, e.g. "
            "runs/multirun/<date>/<time>)")
    with_eval = [r for r in runs if np.isfinite(r.col("eval/success_rate")).any()]
    if not with_eval:
        raise ReportError(f"no evaluation rows (eval/success_rate) in the metrics.csv of any of the "
                          f"{len(runs)} runs under {root} (was eval.enabled=false, or did the runs "
                          "stop before the first evaluation?)")
    for r in runs:
        if r not in with_eval:
            log.warning("skipping %s: no evaluation rows yet", r.path)
    _assign_groups(with_eval)
    _assign_tasks(with_eval)
    return with_eval


def _assign_groups(runs: list[Run]) -> None:
    """Group label = the run's overrides less seed (and less those all runs share); falls back to
    the config keys that vary across runs (less seed, logger, hydra)."""
    if all(r.overrides is not None for r in runs):
        kept = [[o for o in r.overrides if not o.startswith(IGNORED_OVERRIDE_PREFIXES)] for r in runs]
        common = set.intersection(*(set(k) for k in kept)) if kept else set()
        for r, k in zip(runs, kept, strict=True):  # one configuration: what it is
            r.group = " ".join(o for o in k if o not in common) or " ".join(k) or "defaults"
        return
    keys = sorted({k for r in runs for k in r.config})
    varying = [k for k in keys if not k.startswith(IGNORED_CONFIG_PREFIXES)
               and len({repr(r.config.get(k)) for r in runs}) > 1]
    for r in runs:
        r.group = " ".join(f"{k}={r.config.get(k)}" for k in varying) or "one configuration"


def _assign_tasks(runs: list[Run]) -> None:
    """``Run.task``: the ``env.*`` keys whose values differ between the runs ("" when they all
    train on one env)."""
    keys = sorted({k for r in runs for k in r.config if k.startswith("env.")})
    varying = [k for k in keys if len({repr(r.config.get(k)) for r in runs}) > 1]
    for r in runs:
        r.task = " ".join(f"{k.removeprefix('env.')}={r.config.get(k)}" for k in varying)


def unfinished_note(runs: list[Run]) -> str:
    """`` (k unfinished)`` when k of ``runs`` stopped before their ``total_frames``, else ""."""
    n = sum(not r.finished for r in runs)
    return f" ({n} unfinished)" if n else ""


def groups_of(runs: list[Run]) -> dict[str, list[Run]]:
    out: dict[str, list[Run]] = {}
    for r in runs:
        out.setdefault(r.group, []).append(r)
    return out
