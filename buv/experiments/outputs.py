"""What an evaluation writes, shared by ``python -m buv.eval`` and the studies
(``buv.experiments.studies``): one row per episode (``episodes.csv``), a fixed start's aggregate
over its repeats, the CSV writer and JSON-safe values (``metrics.json``, ``study.json``)."""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import math
from pathlib import Path

import torch

from buv import evaluation


def json_safe(v):
    """JSON-safe: NaN/inf -> None, tensors/paths -> plain values."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, torch.Tensor):
        return json_safe(v.tolist())
    if isinstance(v, Path):
        return str(v)
    return v


def write_csv(path: Path, rows: list[dict]) -> None:
    """``rows`` as a CSV file; gzipped where ``path`` ends in ``.gz`` (no time stamp in the gzip
    header, so the same rows give the same bytes)."""
    cols: list[str] = []
    for r in rows:
        cols.extend(k for k in r if k not in cols)
    with contextlib.ExitStack() as stack:
        raw = stack.enter_context(path.open("wb"))
        if path.suffix == ".gz":
            raw = stack.enter_context(gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0))
        f = stack.enter_context(io.TextIOWrapper(raw, encoding="utf-8", newline=""))
        w = csv.DictWriter(f, cols, restval="")
        w.writeheader()
        w.writerows(rows)


def episode_rows(ep: evaluation.Episodes, metrics: dict, **fixed) -> list[dict]:
    """One dict per episode (the rows of ``episodes.csv``), ``fixed`` columns first."""
    rows = []
    keys = [k for k in metrics if not k.startswith("_")]
    for i in range(ep.num):
        row = dict(fixed)
        row.update({"episode": i, "start_x_mm": round(float(ep.starts_mm[i, 0]), 3),
                    "start_y_mm": round(float(ep.starts_mm[i, 1]), 3), "repeat": int(ep.repeat[i])})
        for k in keys:
            v = metrics[k][i]
            row[k] = bool(v) if v.dtype == torch.bool else (
                int(v) if not v.is_floating_point() else round(float(v), 6))
        rows.append(row)
    return rows


def per_start(ep: evaluation.Episodes, metrics: dict) -> list[dict]:
    """Per fixed start (over its repeats): Table III's columns (cumulative reward, control steps
    of the reached repeats), success and how many repeats reached."""
    out = []
    for s in torch.unique(ep.start_index).tolist():
        sel = ep.start_index == s
        agg = evaluation.summarize({k: v[sel] for k, v in metrics.items()})
        x, y = ep.starts_mm[sel][0].tolist()
        out.append({"start_mm": [x, y], **{k: agg[k] for k in (
            "episodes", "success_rate", "reached", "control_steps", "cumulative_reward",
            "err_mean_mm", "lost_episodes")}})
    return out
