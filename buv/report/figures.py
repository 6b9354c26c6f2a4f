"""The report's figures (matplotlib, Agg): learning curves, final scores, performance profiles.

Every figure is written as ``<name>.<format>`` (png, pdf or svg). Titles are off by default (a
figure's caption belongs to the document it goes in); ``titles=True`` adds a descriptive one.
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

from buv.report.runs import Run
from buv.report.stats import Estimate, pointwise_band

FORMATS = ("png", "pdf", "svg")
MARKER_POINTS = 25  # curves with at most this many points get markers
CURVE_METRICS = (("eval/success_rate", "success rate (validation) [-]"),
                 ("eval/cumulative_reward", "cumulative reward (validation) [-]"),
                 ("eval/control_steps", "control steps, reached episodes [steps]"))
DPI = 110

__all__ = ["FORMATS", "curve", "plot_curves", "plot_final", "plot_profiles"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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
    """Mean over runs of each ``CURVE_METRICS`` entry against ``x_key``, with a pointwise 95%
    bootstrap band; control steps average the runs whose validation episodes reached."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(CURVE_METRICS), figsize=(5.0 * len(CURVE_METRICS), 3.9),
                             layout="constrained")
    drawn = False
    for g, (label, runs) in enumerate(groups.items()):
        color = plt.cm.tab10(g % 10)
        for ax, (metric, ylabel) in zip(axes, CURVE_METRICS, strict=True):
            xs, ys = curve(runs, metric, x_key)
            if xs.size == 0:
                continue
            mean, lo, hi = pointwise_band(ys, reps, seed)
            ax.plot(xs, mean, color=color, lw=1.4, label=f"{label} (n={len(runs)})",
                    marker="o" if xs.size <= MARKER_POINTS else None, ms=3.5)
            if np.isfinite(lo).any():
                ax.fill_between(xs, lo, hi, color=color, alpha=0.2, lw=0)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if threshold is not None:
        axes[0].axhline(threshold, color="k", lw=0.7, ls=":")
    axes[0].legend(fontsize=7, loc="best")
    if titles:
        fig.suptitle(f"Learning curves against {xlabel}: mean over seeds, 95% bootstrap band")
    return _save(fig, path)


def plot_final(final: Mapping[str, Mapping[str, dict]], metrics: tuple[tuple[str, str, str], ...],
               path: Path, *, titles: bool = False) -> Path:
    """Per configuration and metric: mean (circle) and IQM (square) of the runs' final scores with
    their 95% CIs. ``final[group][metric]`` = ``{"mean": Estimate, "iqm": Estimate, "runs": n,
    "reached": k}``; a configuration with no finite score (no run reached) is marked "never
    reached" at the axis' top, not drawn at 0."""
    plt = _plt()
    labels = list(final)
    fig, axes = plt.subplots(1, len(metrics), figsize=(max(10, 1.2 * len(labels) + 6), 4.2),
                             layout="constrained")
    x = np.arange(len(labels))
    for ax, (metric, name, _) in zip(axes, metrics, strict=True):
        censored = []
        for i, g in enumerate(labels):
            d = final[g][metric]
            for est, dx, marker, what in ((d["mean"], -0.12, "o", "mean"),
                                          (d["iqm"], 0.12, "s", "IQM")):
                if not math.isfinite(est.value):
                    continue
                err = _yerr(est)
                ax.errorbar(i + dx, est.value, yerr=err, fmt=marker, color="tab:blue" if
                            what == "mean" else "tab:orange", capsize=3, ms=5,
                            label=what if i == 0 or not ax.get_legend_handles_labels()[1] else None)
            if not math.isfinite(d["mean"].value):
                censored.append(i)
            elif d["reached"] < d["runs"]:
                ax.annotate(f"{d['reached']}/{d['runs']} runs", (i, d["mean"].value),
                            xytext=(0, 8), textcoords="offset points", ha="center", fontsize=7)
        for i in censored:
            ax.annotate("never reached", (i, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(0, -4), textcoords="offset points", ha="center", va="top",
                        fontsize=7, color="tab:red", rotation=90)
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
        ax.set_xlim(-0.6, len(labels) - 0.4)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3, axis="y")
        handles, lab = ax.get_legend_handles_labels()
        if handles:
            uniq = dict(zip(lab, handles, strict=True))
            ax.legend(uniq.values(), uniq.keys(), fontsize=7)
    if titles:
        fig.suptitle("Final scores per configuration: mean and IQM over seeds, 95% stratified "
                     "bootstrap CIs")
    return _save(fig, path)


def _yerr(est: Estimate) -> np.ndarray | None:
    if not (math.isfinite(est.low) and math.isfinite(est.high)):
        return None
    return np.array([[est.value - est.low], [est.high - est.value]]).clip(min=0)


def plot_profiles(profiles: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                  taus: np.ndarray, xlabel: str, path: Path, *, titles: bool = False) -> Path | None:
    """Performance profiles: the fraction of runs whose final score exceeds tau, with its 95% CI."""
    if not profiles:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 3.9), layout="constrained")
    for g, (label, (prof, lo, hi)) in enumerate(profiles.items()):
        color = plt.cm.tab10(g % 10)
        ax.plot(taus, prof, color=color, lw=1.4, label=label,
                marker="o" if taus.size <= MARKER_POINTS else None, ms=3.5)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ax.fill_between(taus, lo, hi, color=color, alpha=0.2, lw=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"fraction of runs with score $> \tau$")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    if titles:
        ax.set_title("Performance profiles of the final scores (95% bootstrap CIs)")
    return _save(fig, path)
