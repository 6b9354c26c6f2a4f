"""``python -m buv.report <sweep dir>``: aggregate a training multirun into ``report.md`` and PNGs.

    python -m buv.train -m algo=ddpg,td3,sac supervision=pid,none seed=0,1,2,3,4
    python -m buv.report runs/multirun/<date>/<time>            # writes report.md + *.png there

A run is any folder under the sweep dir holding ``metrics.csv`` (``buv.training.logging``) and
``.hydra/config.yaml``. Runs are grouped by their Hydra overrides less ``seed=`` (and less the
overrides every run shares); without ``overrides.yaml``, by the config keys that differ between runs.

What the report holds (statistics with ``scipy.stats``, not hand-rolled resampling):
  * final evaluation (the last ``eval/*`` row of each run): mean and 95% percentile-bootstrap CI
    over seeds (``scipy.stats.bootstrap``), and the interquartile mean (IQM,
    ``scipy.stats.trim_mean(x, 0.25)``) with its own bootstrap CI;
  * learning curves against env frames and against wall time (``perf/wall_time``, interpolated at
    the evaluation frames), mean over seeds with a pointwise 95% bootstrap band;
  * for each algorithm, with and without supervision, the env frames (and wall seconds) until the
    evaluation success first reaches ``--threshold`` (0.9), and the speed-up ratio
    (frames without / frames with supervision) with a two-sample bootstrap CI -- the paper's claim
    that supervision speeds convergence, measured. Runs that never reach the threshold are counted
    (``reached k/n``) and left out of the means.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from buv.experiments.scenarios import flatten_overrides

log = logging.getLogger("buv.report")

EVAL_METRICS = (("eval/success_rate", "success rate", "{:.2f}"),
                ("eval/control_steps", "control steps", "{:.1f}"),
                ("eval/cumulative_reward", "cumulative reward", "{:.2f}"),
                ("eval/hold_fraction", "hold fraction", "{:.2f}"))
CURVE_METRICS = (("eval/success_rate", "evaluation success rate [-]"),
                 ("eval/cumulative_reward", "evaluation cumulative reward [-]"),
                 ("eval/control_steps", "evaluation control steps [steps]"))
IGNORED_OVERRIDE_PREFIXES = ("seed=", "hydra.", "hydra/", "resume=", "logger", "+logger")
IGNORED_CONFIG_PREFIXES = ("seed", "hydra", "resume", "logger", "num_threads", "device")


class ReportError(ValueError):
    """A sweep dir that cannot be reported on (the message says why)."""


# --- statistics (scipy) ----------------------------------------------------------------------------
def iqm(x, axis=-1):
    """Interquartile mean: the mean of the middle 50% (``scipy.stats.trim_mean(x, 0.25)``)."""
    from scipy.stats import trim_mean

    return trim_mean(x, 0.25, axis=axis)


@dataclass
class Estimate:
    """A point estimate over seeds with its 95% bootstrap CI (NaN when it cannot be computed)."""

    value: float
    low: float
    high: float
    n: int

    def fmt(self, spec: str = "{:.2f}") -> str:
        if self.n == 0 or not math.isfinite(self.value):
            return "-"
        v = spec.format(self.value)
        if self.n < 2 or not (math.isfinite(self.low) and math.isfinite(self.high)):
            return f"{v} (n={self.n})"
        return f"{v} [{spec.format(self.low)}, {spec.format(self.high)}]"


def bootstrap_ci(samples: Sequence[np.ndarray] | np.ndarray, statistic=np.mean,
                 confidence: float = 0.95, n_resamples: int = 5000, seed: int = 0,
                 axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.stats.bootstrap`` with the percentile method (stable for the few seeds of an RL
    sweep, and always inside the data's range for the mean). ``samples``: one array (one-sample
    statistic) or a tuple of arrays (multi-sample, unpaired). Returns (low, high)."""
    from scipy.stats import bootstrap

    data = (samples,) if isinstance(samples, np.ndarray) else tuple(samples)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # degenerate (constant) data and all-NaN resamples
        res = bootstrap(data, statistic, n_resamples=n_resamples, confidence_level=confidence,
                        method="percentile", axis=axis, vectorized=True,
                        rng=np.random.default_rng(seed))
    return np.asarray(res.confidence_interval.low), np.asarray(res.confidence_interval.high)


def estimate(x: Sequence[float], statistic: str = "mean", n_resamples: int = 5000,
             seed: int = 0) -> Estimate:
    """Mean (or IQM) of the finite values of ``x`` with a 95% bootstrap CI (needs n >= 2)."""
    a = np.asarray([v for v in x if v is not None and math.isfinite(v)], dtype=float)
    fn = np.mean if statistic == "mean" else iqm
    if a.size == 0:
        return Estimate(float("nan"), float("nan"), float("nan"), 0)
    value = float(fn(a))
    if a.size < 2:
        return Estimate(value, float("nan"), float("nan"), 1)
    lo, hi = bootstrap_ci(a, fn, n_resamples=n_resamples, seed=seed)
    return Estimate(value, float(lo), float(hi), int(a.size))


def ratio_estimate(num: Sequence[float], den: Sequence[float], n_resamples: int = 5000,
                   seed: int = 0) -> Estimate:
    """mean(num) / mean(den) with a two-sample (unpaired) bootstrap CI."""
    a = np.asarray([v for v in num if math.isfinite(v)], dtype=float)
    b = np.asarray([v for v in den if math.isfinite(v)], dtype=float)
    if a.size == 0 or b.size == 0 or b.mean() == 0:
        return Estimate(float("nan"), float("nan"), float("nan"), 0)
    value = float(a.mean() / b.mean())
    if a.size < 2 or b.size < 2:
        return Estimate(value, float("nan"), float("nan"), min(a.size, b.size))

    def ratio(x, y, axis=-1):
        return np.mean(x, axis=axis) / np.mean(y, axis=axis)

    lo, hi = bootstrap_ci((a, b), ratio, n_resamples=n_resamples, seed=seed)
    return Estimate(value, float(lo), float(hi), min(a.size, b.size))


# --- runs -----------------------------------------------------------------------------------------
@dataclass
class Run:
    path: Path
    config: dict  # flattened (dotted keys)
    overrides: list[str] | None
    columns: dict[str, np.ndarray]  # metrics.csv, one float array per column
    group: str = ""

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

    def col(self, name: str) -> np.ndarray:
        n = len(next(iter(self.columns.values()))) if self.columns else 0
        return self.columns.get(name, np.full(n, np.nan))

    def evals(self) -> dict[str, np.ndarray]:
        """The evaluation rows: ``frames``, ``wall_time`` (interpolated) and every ``eval/*``."""
        sr = self.col("eval/success_rate")
        rows = np.isfinite(sr)
        frames = self.col("frames")[rows]
        out = {k: v[rows] for k, v in self.columns.items() if k.startswith("eval/")}
        out["frames"] = frames
        out["wall_time"] = self.wall_time_at(frames)
        return out

    def wall_time_at(self, frames: np.ndarray) -> np.ndarray:
        """``perf/wall_time`` at ``frames``, linearly interpolated between the training log rows
        (0 s at 0 frames); NaN if the run logged no wall time."""
        w = self.col("perf/wall_time")
        f = self.col("frames")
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

    def pid(self) -> dict[str, float]:
        sr = self.col("pid/success_rate")
        rows = np.flatnonzero(np.isfinite(sr))
        if not rows.size:
            return {}
        i = rows[0]
        return {k: float(v[i]) for k, v in self.columns.items() if k.startswith("pid/")}


def _read_metrics(path: Path) -> dict[str, np.ndarray]:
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

    cols = {h: np.array([num(r[i]) if i < len(r) else float("nan") for r in rows], dtype=float)
            for i, h in enumerate(header)}
    return cols


def find_runs(sweep_dir: str | Path) -> list[Run]:
    """Every run under ``sweep_dir`` (the dir itself if it is a run), sorted by path (job order)."""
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
        runs.append(Run(d, flatten_overrides(cfg), [str(o) for o in overrides or []] if overrides is not None
                        else None, _read_metrics(d / "metrics.csv")))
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
    assign_groups(with_eval)
    return with_eval


def assign_groups(runs: list[Run]) -> None:
    """Group label = the run's overrides less seed (and less those all runs share); falls back to
    the config keys that vary across runs (less seed, logger, hydra)."""
    if all(r.overrides is not None for r in runs):
        kept = [[o for o in r.overrides if not o.startswith(IGNORED_OVERRIDE_PREFIXES)] for r in runs]
        common = set.intersection(*(set(k) for k in kept)) if kept else set()
        for r, k in zip(runs, kept, strict=True):
            r.group = " ".join(o for o in k if o not in common) or "all runs"
        return
    keys = sorted({k for r in runs for k in r.config})
    varying = [k for k in keys if not k.startswith(IGNORED_CONFIG_PREFIXES)
               and len({repr(r.config.get(k)) for r in runs}) > 1]
    for r in runs:
        r.group = " ".join(f"{k}={r.config.get(k)}" for k in varying) or "all runs"


def groups_of(runs: list[Run]) -> dict[str, list[Run]]:
    out: dict[str, list[Run]] = {}
    for r in runs:
        out.setdefault(r.group, []).append(r)
    return out


# --- per-run figures -----------------------------------------------------------------------------
def final_eval(run: Run) -> dict[str, float]:
    ev = run.evals()
    out = {k: float(v[-1]) for k, v in ev.items() if k.startswith("eval/")}
    out["frames"] = float(ev["frames"][-1])
    out["best_success_rate"] = float(np.nanmax(ev["eval/success_rate"]))
    return out


def time_to_threshold(run: Run, threshold: float = 0.9, metric: str = "eval/success_rate"
                      ) -> tuple[float, float]:
    """(env frames, wall seconds) at the first evaluation with ``metric >= threshold``; NaN if none."""
    ev = run.evals()
    v = ev.get(metric)
    if v is None:
        return float("nan"), float("nan")
    hit = np.flatnonzero(np.nan_to_num(v, nan=-np.inf) >= threshold)
    if not hit.size:
        return float("nan"), float("nan")
    i = hit[0]
    return float(ev["frames"][i]), float(ev["wall_time"][i])


def curve(runs: list[Run], metric: str, x_key: str = "frames", points: int = 80
          ) -> tuple[np.ndarray, np.ndarray]:
    """Runs' ``metric`` on a common x grid (``frames`` or ``wall_time``) by linear interpolation:
    (x [P], y [runs, P]). The grid spans all runs; a run is NaN before its first evaluation and
    keeps its last value after its end (a finished run's policy stays what it was)."""
    series = []
    for r in runs:
        ev = r.evals()
        x, y = ev[x_key], ev.get(metric, np.full(ev[x_key].shape, np.nan))
        ok = np.isfinite(x)
        if ok.any():
            series.append((x[ok], y[ok]))
    if not series:
        return np.zeros(0), np.zeros((0, 0))
    xs = np.unique(np.concatenate([s[0] for s in series]))
    if xs.size > points:
        xs = np.linspace(xs[0], xs[-1], points)
    ys = np.stack([_interp_nan(xs, sx, sy) for sx, sy in series])
    return xs, ys


def _interp_nan(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """np.interp, but NaN before ``xp[0]`` and wherever a neighbouring sample is NaN (an unreached
    control-steps value stays missing instead of being invented); the last value is held after
    ``xp[-1]``."""
    order = np.argsort(xp, kind="stable")
    xp, fp = xp[order], fp[order]
    out = np.interp(x, xp, np.nan_to_num(fp, nan=0.0))
    idx = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 1)
    nxt = np.clip(idx + 1, 0, len(xp) - 1)
    bad = np.isnan(fp[idx]) | (np.isnan(fp[nxt]) & (x > xp[idx])) | (x < xp[0])
    out[bad] = np.nan
    return out


def _nanmean(x, axis=-1):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=axis)


def band(ys: np.ndarray, n_resamples: int = 2000, seed: int = 0
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pointwise mean over runs and its 95% bootstrap band (NaN band for one run)."""
    mean = _nanmean(ys, axis=0)
    if ys.shape[0] < 2:
        nan = np.full(mean.shape, np.nan)
        return mean, nan, nan
    lo, hi = bootstrap_ci(ys, _nanmean, n_resamples=n_resamples, seed=seed, axis=0)
    return mean, lo, hi


# --- the report ----------------------------------------------------------------------------------
@dataclass
class ReportConfig:
    threshold: float = 0.9  # evaluation success to reach for "frames to threshold"
    metric: str = "eval/success_rate"
    n_resamples: int = 5000  # bootstrap resamples
    seed: int = 0  # bootstrap RNG seed (the report is deterministic)
    out_dir: Path | None = None  # default: the sweep dir
    extra: dict = field(default_factory=dict)


def _plot_curves(groups: dict[str, list[Run]], x_key: str, xlabel: str, path: Path,
                 cfg: ReportConfig) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(CURVE_METRICS), figsize=(5.0 * len(CURVE_METRICS), 3.9),
                             layout="constrained")
    drawn = False
    for g, (label, runs) in enumerate(groups.items()):
        color = plt.cm.tab10(g % 10)
        for ax, (metric, ylabel) in zip(axes, CURVE_METRICS, strict=True):
            xs, ys = curve(runs, metric, x_key)
            if xs.size == 0:
                continue
            mean, lo, hi = band(ys, min(cfg.n_resamples, 2000), cfg.seed)
            ax.plot(xs, mean, color=color, lw=1.4, label=f"{label} (n={len(runs)})")
            if np.isfinite(lo).any():
                ax.fill_between(xs, lo, hi, color=color, alpha=0.2, lw=0)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    axes[0].axhline(cfg.threshold, color="k", lw=0.7, ls=":")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Learning curves (mean over seeds, 95% bootstrap band) against {xlabel}")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _plot_final(groups: dict[str, list[Run]], path: Path, cfg: ReportConfig) -> Path:
    """Fig. 6 style: final cumulative reward and control steps per group (mean, 95% CI)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(groups)
    fig, axes = plt.subplots(1, 3, figsize=(max(10, 1.2 * len(labels) + 6), 4.2), layout="constrained")
    x = np.arange(len(labels))
    for ax, (metric, name, _) in zip(axes, EVAL_METRICS[:3], strict=True):
        ests = [estimate([final_eval(r).get(metric, np.nan) for r in groups[g]], "mean",
                         cfg.n_resamples, cfg.seed) for g in labels]
        vals = np.array([e.value for e in ests])
        err = np.array([[e.value - e.low if math.isfinite(e.low) else 0.0 for e in ests],
                        [e.high - e.value if math.isfinite(e.high) else 0.0 for e in ests]])
        ax.bar(x, np.nan_to_num(vals), yerr=np.nan_to_num(err), capsize=3, color="tab:blue",
               alpha=0.8)
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel(f"final {name}")
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Fig. 6 style: final evaluation per configuration (mean over seeds, 95% CI)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def build_report(sweep_dir: str | Path, cfg: ReportConfig | None = None) -> dict:
    """Write ``report.md`` and the PNGs into the sweep dir (or ``cfg.out_dir``); returns the numbers
    (``groups``: per group the final-eval estimates; ``threshold``: per (algo, supervision) the
    frames/wall time to the threshold; ``speedup``: per algorithm)."""
    cfg = cfg or ReportConfig()
    runs = find_runs(sweep_dir)
    out_dir = Path(cfg.out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = groups_of(runs)
    ns, seed = cfg.n_resamples, cfg.seed
    result: dict = {"runs": len(runs), "groups": {}, "threshold": {}, "speedup": {}}

    # final evaluation per group
    lines = [f"# Training report: `{Path(sweep_dir)}`", "",
             f"{len(runs)} runs in {len(groups)} configurations. Mean [95% bootstrap CI] over seeds "
             f"(scipy.stats.bootstrap, percentile, {ns} resamples); IQM = interquartile mean "
             "(scipy.stats.trim_mean 0.25; equals the mean for fewer than 4 seeds). Control steps "
             "average over the starts that were reached.", "",
             "## Final evaluation (last evaluation of each run, the paper's four starts)", "",
             "| configuration | seeds | frames | " + " | ".join(
                 f"{n} (mean) | {n} (IQM)" for _, n, _ in EVAL_METRICS) + " |",
             "|" + "---|" * (3 + 2 * len(EVAL_METRICS))]
    for label, rs in groups.items():
        finals = [final_eval(r) for r in rs]
        row = {"seeds": [r.seed for r in rs], "frames": [f["frames"] for f in finals]}
        cells = []
        for metric, _, spec in EVAL_METRICS:
            vals = [f.get(metric, float("nan")) for f in finals]
            m, q = estimate(vals, "mean", ns, seed), estimate(vals, "iqm", ns, seed)
            row[metric] = {"values": vals, "mean": m.__dict__, "iqm": q.__dict__}
            cells += [m.fmt(spec), q.fmt(spec)]
        result["groups"][label] = row
        frames = f"{min(row['frames']):.0f}" if len(set(row["frames"])) == 1 else \
            f"{min(row['frames']):.0f}-{max(row['frames']):.0f}"
        lines.append(f"| {label} | {len(rs)} | {frames} | " + " | ".join(cells) + " |")

    # frames to threshold, per (algo, supervision)
    by_as: dict[tuple[str, bool | None], list[Run]] = {}
    for r in runs:
        by_as.setdefault((r.algo, r.supervised), []).append(r)
    pct = f"{cfg.threshold:.0%}"
    lines += ["", f"## Frames to {pct} evaluation success (`{cfg.metric}` >= {cfg.threshold})", "",
              "First evaluation at which the success rate reached the threshold; runs that never "
              "did are counted in *reached* and left out of the means.", "",
              "| algorithm | supervision | reached | frames (mean [CI]) | frames (IQM) | "
              "wall time [s] (mean [CI]) |", "|---|---|---|---|---|---|"]
    for (algo, sup), rs in sorted(by_as.items(), key=lambda kv: (kv[0][0], not kv[0][1])):
        hits = [time_to_threshold(r, cfg.threshold, cfg.metric) for r in rs]
        fr, wt = [h[0] for h in hits], [h[1] for h in hits]
        reached = sum(math.isfinite(f) for f in fr)
        m, q, w = estimate(fr, "mean", ns, seed), estimate(fr, "iqm", ns, seed), \
            estimate(wt, "mean", ns, seed)
        key = f"{algo}/{'pid' if sup else 'none' if sup is not None else '?'}"
        result["threshold"][key] = {"frames": fr, "wall_time": wt, "reached": reached,
                                    "runs": len(rs), "mean": m.__dict__, "iqm": q.__dict__,
                                    "wall_mean": w.__dict__}
        sup_s = "yes" if sup else ("no" if sup is not None else "?")
        lines.append(f"| {algo} | {sup_s} | {reached}/{len(rs)} | {m.fmt('{:.0f}')} | "
                     f"{q.fmt('{:.0f}')} | {w.fmt('{:.1f}')} |")
    speed_lines = []
    for algo in sorted({a for a, _ in by_as}):
        with_s, without = by_as.get((algo, True)), by_as.get((algo, False))
        if not with_s or not without:
            continue
        f_with = [time_to_threshold(r, cfg.threshold, cfg.metric)[0] for r in with_s]
        f_wo = [time_to_threshold(r, cfg.threshold, cfg.metric)[0] for r in without]
        ratio = ratio_estimate(f_wo, f_with, ns, seed)
        result["speedup"][algo] = ratio.__dict__
        speed_lines.append(f"| {algo} | {ratio.fmt('{:.2f}')} | "
                           f"{sum(map(math.isfinite, f_with))}/{len(f_with)} | "
                           f"{sum(map(math.isfinite, f_wo))}/{len(f_wo)} |")
    if speed_lines:
        lines += ["", "Speed-up from supervision: mean frames without / mean frames with "
                  "(> 1: supervision converges faster; two-sample bootstrap CI).", "",
                  "| algorithm | speed-up | reached with | reached without |", "|---|---|---|---|",
                  *speed_lines]

    # PID baseline (logged once per run at frame 0)
    pids = [r.pid() for r in runs if r.pid()]
    if pids:
        lines += ["", "## PID baseline (the supervisor alone, same starts)", "",
                  "| metric | mean over runs |", "|---|---|"]
        for metric, name, spec in EVAL_METRICS:
            k = metric.replace("eval/", "pid/")
            vals = [p.get(k, float("nan")) for p in pids]
            lines.append(f"| {name} | {estimate(vals, 'mean', ns, seed).fmt(spec)} |")

    # figures
    figs = [p for p in (
        _plot_curves(groups, "frames", "env frames", out_dir / "learning_curves_frames.png", cfg),
        _plot_curves(groups, "wall_time", "wall time [s]", out_dir / "learning_curves_wall_time.png",
                     cfg),
        _plot_final(groups, out_dir / "fig06_final_eval.png", cfg)) if p is not None]
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs]
    lines += ["", "## Runs", "", "| run | configuration | seed | frames |", "|---|---|---|---|"]
    for r in runs:
        lines.append(f"| `{r.path.relative_to(Path(sweep_dir)) if r.path != Path(sweep_dir) else '.'}`"
                     f" | {r.group} | {r.seed} | {final_eval(r)['frames']:.0f} |")
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    result["figures"] = [p.name for p in figs]
    result["report"] = str(out_dir / "report.md")
    return result


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(prog="python -m buv.report", description=__doc__.split("\n\n")[0])
    p.add_argument("sweep_dir", help="a multirun dir of python -m buv.train -m (or one run dir)")
    p.add_argument("--threshold", type=float, default=0.9, help="evaluation success to reach (0.9)")
    p.add_argument("--metric", default="eval/success_rate", help="metrics.csv column for the threshold")
    p.add_argument("--resamples", type=int, default=5000, help="bootstrap resamples (5000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap RNG seed")
    p.add_argument("--out", default=None, help="output dir (default: the sweep dir)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        res = build_report(a.sweep_dir, ReportConfig(a.threshold, a.metric, a.resamples, a.seed,
                                                     Path(a.out) if a.out else None))
    except ReportError as err:
        print(f"report error: {err}", file=sys.stderr)
        return 2
    log.info("wrote %s (%d runs, figures: %s)", res["report"], res["runs"], ", ".join(res["figures"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
