"""The report's figures (matplotlib, Agg): learning curves, final scores, performance profiles.

Every figure is written as ``<name>.<format>`` (png, pdf or svg). Configurations carry their short
names (``buv.report.labels``: "DDPG + PID"); each figure states its interval below the panels and
keeps its key outside the data; rates are drawn from 0; curves and profiles are small multiples (a
panel per configuration, the others in grey behind it), so that no two bands overlap. Titles are
off by default (a figure's caption belongs to the document it goes in); ``titles=True`` adds one.
Curves with few points carry markers, so that an interpolated segment is not read as data.
A configuration none of whose runs reached the target has no control-steps point: it is marked
"never reached" (censored), never drawn at 0 steps.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from buv.report.config import FORMATS
from buv.report.labels import short_labels
from buv.report.runs import Run
from buv.report.stats import Estimate, pointwise_band

MARKER_POINTS = 25  # curves with at most this many points get markers
CURVE_METRICS = (("eval/success_rate", "success rate (validation)"),
                 ("eval/cumulative_reward", "cumulative reward (validation)"),
                 ("eval/control_steps", "control steps (reached episodes)"))
THRESHOLD_METRIC = "eval/success_rate"  # the curves' threshold line is a success rate
RATE_METRICS = ("eval/success_rate", "eval/reach_rate", "eval/hold_fraction")  # axes from 0
METRIC_NAMES = {"eval/success_rate": "validation success rate",
                "eval/cumulative_reward": "validation cumulative reward"}
DPI = 110

__all__ = ["FORMATS", "curve", "plot_curves", "plot_final", "plot_profiles"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _key(*entries: tuple[str, dict]) -> list:
    """Legend handles without data: ("line", Line2D kwargs) or ("patch", Patch kwargs)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [Line2D([], [], **kw) if kind == "line" else Patch(**kw) for kind, kw in entries]


def _save(fig, path: Path) -> Path:
    plt = _plt()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def curve(runs: list[Run], metric: str, x_key: str = "frames", points: int = 80
          ) -> tuple[np.ndarray, np.ndarray]:
    """Runs' ``metric`` on a common x grid (``frames`` or ``wall_time``) by linear interpolation:
    (x [P], y [runs, P]). The grid is the union of the runs' evaluation points (evenly spaced
    when there are more than ``points``); a run is NaN before its first evaluation and keeps its
    last value after its end (a finished run's policy stays what it was)."""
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
    return xs, np.stack([_interp_nan(xs, sx, sy) for sx, sy in series])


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


def plot_curves(groups: Mapping[str, list[Run]], x_key: str, xlabel: str, path: Path, *,
                threshold: float | None = None, reps: int = 2000, seed: int = 0,
                titles: bool = False) -> Path | None:
    """Small multiples: a row per ``CURVE_METRICS`` entry, a column per configuration (its short
    name, ``buv.report.labels``). Each panel: the configuration's mean over runs against
    ``x_key`` with a pointwise 95% bootstrap band, the other configurations' means in grey behind
    it; control steps average the runs whose validation episodes reached. The key and what the
    band is sit below the panels, outside the data."""
    plt = _plt()
    labels = short_labels(groups)
    data = {g: [curve(runs, metric, x_key) for metric, _ in CURVE_METRICS]
            for g, runs in groups.items()}
    data = {g: c for g, c in data.items() if any(xs.size for xs, _ in c)}
    if not data:
        return None
    ncol = len(data)
    fig, axes = plt.subplots(len(CURVE_METRICS), ncol, figsize=(max(2.6 * ncol, 4.2), 7.2),
                             sharex=True, sharey="row", layout="constrained", squeeze=False)
    for col, (g, curves) in enumerate(data.items()):
        color = plt.cm.tab10(list(groups).index(g) % 10)
        axes[0, col].set_title(f"{labels[g]}\n(n = {len(groups[g])} seeds)", fontsize=9)
        for row, (xs, ys) in enumerate(curves):
            ax = axes[row, col]
            for other, oc in data.items():  # context: the other configurations' means
                if other != g and oc[row][0].size:
                    ax.plot(oc[row][0], _nanmean(oc[row][1]), color="0.75", lw=0.8, zorder=1)
            if xs.size == 0:
                continue
            mean, lo, hi = pointwise_band(ys, reps, seed)
            if np.isfinite(lo).any():
                ax.fill_between(xs, lo, hi, color=color, alpha=0.25, lw=0, zorder=2)
            ax.plot(xs, mean, color=color, lw=1.6, zorder=3,
                    marker="o" if xs.size <= MARKER_POINTS else None, ms=3)
    for row, (metric, ylabel) in enumerate(CURVE_METRICS):
        axes[row, 0].set_ylabel(ylabel, fontsize=9)
        for ax in axes[row]:
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=8)
            if threshold is not None and metric == THRESHOLD_METRIC:
                ax.axhline(threshold, color="k", lw=0.8, ls=":", zorder=4)
        if metric == THRESHOLD_METRIC:
            axes[row, 0].set_ylim(0, 1.02)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel, fontsize=9)
    if threshold is not None:
        axes[0, 0].annotate(f"threshold {threshold:g}", (0.02, threshold), fontsize=7,
                            xycoords=("axes fraction", "data"), xytext=(0, 2),
                            textcoords="offset points", va="bottom")
    handles = _key(("line", dict(color="k", lw=1.6, label="mean over seeds")),
                   ("patch", dict(color="k", alpha=0.25, lw=0, label="pointwise 95% bootstrap CI")),
                   ("line", dict(color="0.75", lw=0.8, label="the other configurations' means")),
                   *([("line", dict(color="k", lw=0.8, ls=":",
                                    label=f"success threshold {threshold:g}"))]
                     if threshold is not None else []))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8,
               frameon=False, title_fontsize=8,
               title=f"bands: pointwise 95% bootstrap CI of the mean over "
                     f"{_seeds_text(len(r) for r in groups.values())} (runs resampled at each "
                     "point)")
    if titles:
        fig.suptitle(f"Learning curves against {xlabel}: mean over seeds, 95% bootstrap band")
    return _save(fig, path)


def _nanmean(ys: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a point no run has yet
        return np.nanmean(ys, axis=0)


def _seeds_text(counts) -> str:
    """``n = 5 seeds`` (or ``n = 3-5 seeds per configuration``)."""
    counts = sorted(set(counts))
    if len(counts) == 1:
        return f"n = {counts[0]} seeds"
    return f"n = {counts[0]}-{counts[-1]} seeds per configuration"


def _readable(text: str) -> str:
    for metric, name in METRIC_NAMES.items():
        text = text.replace(metric, name)
    return text


def plot_final(final: Mapping[str, Mapping[str, dict]], metrics: tuple[tuple[str, str, str], ...],
               path: Path, *, titles: bool = False) -> Path:
    """Per configuration (its short name) and metric: mean (circle) and IQM (square) of the runs'
    final scores with their 95% CIs. ``final[group][metric]`` = ``{"mean": Estimate, "iqm":
    Estimate, "runs": n, "reached": k}``; a configuration with no finite score (no run reached) is
    marked "never reached" at the axis' top, not drawn at 0. Rates start at 0; the key and what
    the bars are sit outside the data."""
    plt = _plt()
    groups = list(final)
    labels = short_labels(groups)
    fig, axes = plt.subplots(1, len(metrics), figsize=(max(10, 1.2 * len(groups) + 6), 4.2),
                             layout="constrained")
    x = np.arange(len(groups))
    rotate = max(len(labels[g]) for g in groups) * len(groups) > 48  # would the ticks touch?
    for ax, (metric, name, _) in zip(axes, metrics, strict=True):
        censored = []
        for i, g in enumerate(groups):
            d = final[g][metric]
            for est, dx, marker, color in ((d["mean"], -0.12, "o", "tab:blue"),
                                           (d["iqm"], 0.12, "s", "tab:orange")):
                if math.isfinite(est.value):
                    ax.errorbar(i + dx, est.value, yerr=_yerr(est), fmt=marker, color=color,
                                capsize=3, ms=5)
            if not math.isfinite(d["mean"].value):
                censored.append(i)
            elif d["reached"] < d["runs"]:
                ax.annotate(f"{d['reached']}/{d['runs']} runs", (i, d["mean"].value),
                            xytext=(0, 8), textcoords="offset points", ha="center", fontsize=7)
        for i in censored:
            ax.annotate("never reached", (i, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(0, -4), textcoords="offset points", ha="center", va="top",
                        fontsize=7, color="tab:red", rotation=90)
        ax.set_xticks(x, [labels[g] for g in groups], rotation=30 if rotate else 0,
                      ha="right" if rotate else "center", fontsize=8)
        ax.set_xlim(-0.6, len(groups) - 0.4)
        ax.set_ylabel(name)
        if metric in RATE_METRICS:
            ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3, axis="y")
    handles = _key(("line", dict(color="tab:blue", marker="o", ls="", label="mean")),
                   ("line", dict(color="tab:orange", marker="s", ls="",
                                 label="IQM (interquartile mean)")))
    fig.legend(handles=handles, loc="outside upper center", ncols=2, fontsize=8, frameon=False)
    n = _seeds_text(final[g][metrics[0][0]]["runs"] for g in groups)
    fig.supxlabel(f"a run's score: its final evaluations on the validation set; error bars: "
                  f"95% stratified bootstrap CI over {n} (rliable)", fontsize=8)
    if titles:
        fig.suptitle("Final scores per configuration: mean and IQM over seeds, 95% stratified "
                     "bootstrap CIs")
    return _save(fig, path)


def _yerr(est: Estimate) -> np.ndarray | None:
    if not (math.isfinite(est.low) and math.isfinite(est.high)):
        return None
    return np.array([[est.value - est.low], [est.high - est.value]]).clip(min=0)


def plot_profiles(profiles: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                  taus: np.ndarray, xlabel: str, path: Path, *, titles: bool = False,
                  runs: Mapping[str, int] | None = None) -> Path | None:
    """Performance profiles as small multiples, a panel per configuration (its short name): the
    fraction of runs whose final score exceeds tau, with its 95% CI, the other configurations'
    profiles in grey behind it. ``runs``: the seeds of each configuration, for the caption."""
    if not profiles:
        return None
    plt = _plt()
    labels = short_labels(profiles)
    ncol = len(profiles)
    fig, axes = plt.subplots(1, ncol, figsize=(max(2.6 * ncol, 4.2), 3.3), sharey=True,
                             layout="constrained", squeeze=False)
    marker = "o" if taus.size <= MARKER_POINTS else None
    for col, (g, (prof, lo, hi)) in enumerate(profiles.items()):
        ax = axes[0, col]
        color = plt.cm.tab10(col % 10)
        for other, (oprof, _, _) in profiles.items():
            if other != g:
                ax.plot(taus, oprof, color="0.75", lw=0.8, zorder=1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ax.fill_between(taus, lo, hi, color=color, alpha=0.25, lw=0, zorder=2)
        ax.plot(taus, prof, color=color, lw=1.6, marker=marker, ms=3, zorder=3)
        ax.set_title(labels[g], fontsize=9)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
    axes[0, 0].set_ylabel(r"fraction of runs with score $> \tau$", fontsize=9)
    fig.supxlabel(_readable(xlabel), fontsize=9)
    n = _seeds_text(runs.values()) if runs else "the seeds of each configuration"
    fig.text(0.5, 0, f"bands: 95% stratified bootstrap CI over {n} (rliable); grey: the other "
             "configurations' profiles", ha="center", va="top", fontsize=8)
    if titles:
        fig.suptitle("Performance profiles of the final scores (95% bootstrap CIs)")
    return _save(fig, path)
