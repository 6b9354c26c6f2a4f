"""Plots in the style of the paper's figures (matplotlib, Agg backend: no display needed).

Each function takes one condition's rollouts, ``{controller label: Episodes}``, draws the first
repeat of every start (metrics use all repeats) and writes one PNG:

  paths   world-frame paths of vehicle and target, disturbance onsets as red circles (Figs. 7-9)
  body    target position in the body frame over time, x_o and y_o [mm] (Figs. 12, 18, 21, 22)
  fins    raw policy frequencies and the executed (shaped / disturbed) ones (Figs. 13, 14, 19)
  reward  eq. 7's per-step reward over time (Figs. 15, 20, 23)
  bars    cumulative reward and control steps per controller and start (Fig. 7c-d)

Frames follow Fossen: world x north, y east, body x forward, y starboard; positions in mm, time in s.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from buv.evaluation import Episodes, to_body  # noqa: E402
from buv.experiments.scenarios import Scenario  # noqa: E402

START_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
CONTROLLER_COLORS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown",
                     "tab:pink", "tab:gray", "tab:olive", "tab:cyan")
DPI = 110


def _fig_title(fig_label: str) -> str:
    """``fig07`` -> ``Fig. 7``; ``fig13-14`` -> ``Figs. 13-14``."""
    body = fig_label.removeprefix("fig")
    if "-" in body:
        a, b = body.split("-", 1)
        return f"Figs. {int(a)}-{int(b)}"
    return f"Fig. {int(body)}" if body.isdigit() else fig_label


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _first_repeat(ep: Episodes) -> list[int]:
    return [i for i in range(ep.num) if int(ep.repeat[i]) == 0]


def _valid(ep: Episodes, i: int) -> int:
    return int(ep.traj["alive"][i].squeeze(-1).sum())


def _time(ep: Episodes, i: int, with_start: bool = True) -> np.ndarray:
    n = _valid(ep, i)
    t = ep.traj["step_count"][i, :n].squeeze(-1).double().numpy() * ep.control_dt
    return np.concatenate(([0.0], t)) if with_start else t


def _onsets(ep: Episodes, i: int) -> np.ndarray:
    """Steps (indices into the trajectory) at which any disturbance event begins."""
    n = _valid(ep, i)
    if not ep.flags:
        return np.zeros(0, dtype=int)
    active = torch.stack([ep.traj[k][i, :n].squeeze(-1) for k in ep.flags]).any(0).numpy()
    prev = np.concatenate(([False], active[:-1]))
    return np.flatnonzero(active & ~prev)


def _start_label(ep: Episodes, i: int) -> str:
    x, y = ep.starts_mm[i].tolist()
    return f"({x:.0f}, {y:.0f}) mm"


def plot_paths(runs: Mapping[str, Episodes], scenario: Scenario, condition: str,
               out_dir: str | os.PathLike) -> Path:
    """World-frame paths of the vehicles (one colour per controller) and of the target (black)."""
    fig, ax = plt.subplots(figsize=(6.4, 5.2), layout="constrained")
    for c, (label, ep) in enumerate(runs.items()):
        color = CONTROLLER_COLORS[c % len(CONTROLLER_COLORS)]
        for j, i in enumerate(_first_repeat(ep)):
            n = _valid(ep, i)
            xy = torch.cat((ep.initial["vehicle_pose"][i, None, :2],
                            ep.traj["vehicle_pose"][i, :n, :2])).numpy() * 1000.0
            ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.2,
                    label=label if j == 0 else None)
            ax.plot(xy[0, 0], xy[0, 1], "o", color=color, ms=4)
            on = _onsets(ep, i)
            if on.size:
                ax.plot(xy[on + 1, 0], xy[on + 1, 1], "o", mfc="none", mec="red", ms=8, mew=1.2,
                        label="disturbance" if (c == 0 and j == 0) else None)
            if c == 0:
                tw = torch.cat((ep.initial["target_world"][i, None],
                                ep.traj["target_world"][i, :n])).numpy() * 1000.0
                ax.plot(tw[:, 0], tw[:, 1], "k--", lw=1.0, label="target" if j == 0 else None)
                ax.plot(tw[-1, 0], tw[-1, 1], "k*", ms=9)
    ax.set_xlabel("world x (north) [mm]")
    ax.set_ylabel("world y (east) [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig_label = scenario.figure("paths")
    ax.set_title(f"{_fig_title(fig_label)} style: vehicle and target paths -- {condition}")
    return _save(fig, Path(out_dir) / f"{fig_label}_paths_{condition}.png")


def plot_body(runs: Mapping[str, Episodes], scenario: Scenario, condition: str,
              out_dir: str | os.PathLike, tolerance_mm: float = 15.0,
              center_mm: tuple[float, float] = (400.0, 0.0)) -> Path:
    """x_o and y_o of the target in the body frame [mm] over time [s], one column per controller,
    one colour per start; the observed (noisy) position where a state disturbance is active."""
    cols = len(runs)
    fig, axes = plt.subplots(2, cols, figsize=(4.6 * cols, 5.6), sharex=True, sharey="row",
                             squeeze=False, layout="constrained")
    for c, (label, ep) in enumerate(runs.items()):
        tb = ep.true_target_body() * 1000.0
        tb0 = _to_body0(ep) * 1000.0
        obs = ep.traj["target_body"][..., :2] * 1000.0
        for j, i in enumerate(_first_repeat(ep)):
            n = _valid(ep, i)
            t = _time(ep, i)
            color = START_COLORS[j % len(START_COLORS)]
            for r, (ax, ref) in enumerate(zip(axes[:, c], center_mm, strict=True)):
                y = np.concatenate(([float(tb0[i, r])], tb[i, :n, r].numpy()))
                ax.plot(t, y, color=color, lw=1.2, label=_start_label(ep, i) if r == 0 else None)
                noisy = ep.traj.get("state_disturbance_active", None)
                if noisy is not None:
                    m = noisy[i, :n].squeeze(-1).numpy()
                    if m.any():
                        ax.plot(t[1:][m], obs[i, :n, r].numpy()[m], ".", color=color, ms=3, alpha=0.6)
                on = _onsets(ep, i)
                if on.size:
                    ax.plot(t[on + 1], y[on + 1], "o", mfc="none", mec="red", ms=7)
                if j == 0:
                    ax.axhline(ref, color="k", lw=0.8)
                    ax.axhspan(ref - tolerance_mm, ref + tolerance_mm, color="0.85", zorder=0)
        axes[0, c].set_title(label)
        axes[1, c].set_xlabel("time [s]")
    axes[0, 0].set_ylabel("target x_o in body frame [mm]")
    axes[1, 0].set_ylabel("target y_o in body frame [mm]")
    axes[0, 0].legend(fontsize=7, loc="best")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig_label = scenario.figure("body")
    fig.suptitle(f"{_fig_title(fig_label)} style: target position in the body frame -- {condition} "
                 f"(grey: +-{tolerance_mm:.0f} mm tolerance around P_c)")
    return _save(fig, Path(out_dir) / f"{fig_label}_body_{condition}.png")


def _to_body0(ep: Episodes) -> torch.Tensor:
    return to_body(ep.initial["vehicle_pose"], ep.initial["target_world"])


def plot_fins(runs: Mapping[str, Episodes], scenario: Scenario, condition: str,
              out_dir: str | os.PathLike, episode: int = 0) -> Path:
    """For one episode: the policy's raw frequencies (Fig. 13) and the executed ones after the
    Gompertz shaping and any control disturbance (Fig. 14), per controller (rows)."""
    rows = len(runs)
    fig, axes = plt.subplots(rows, 2, figsize=(10, 2.6 * rows + 0.6), sharex=True, sharey=True,
                             squeeze=False, layout="constrained")
    for r, (label, ep) in enumerate(runs.items()):
        i = min(max(episode, 0), ep.num - 1)
        n = _valid(ep, i)
        t = _time(ep, i, with_start=False) - ep.control_dt  # the action at step k acts from t_k
        raw = ep.traj["action"][i, :n].clamp(-1, 1).numpy()
        exe = ep.traj["fin_command"][i, :n].numpy()
        for c, (ax, data, what) in enumerate(zip(axes[r], (raw, exe),
                                                 ("policy output", "executed"), strict=True)):
            ax.step(t, data[:, 0], where="post", color="tab:blue", lw=1.1, label="fin 1 (left)")
            ax.step(t, data[:, 1], where="post", color="tab:orange", lw=1.1, label="fin 2 (right)")
            on = _onsets(ep, i)
            if on.size:
                ax.plot(t[on], data[on, 0], "o", mfc="none", mec="red", ms=6)
            ax.set_ylim(-1.08, 1.08)
            ax.grid(alpha=0.3)
            ax.set_title(f"{label}: {what}" + (f" ({_start_label(ep, i)} start)" if c == 0 else ""),
                         fontsize=9)
        axes[r, 0].set_ylabel("fin frequency [-1, 1]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig_label = scenario.figure("fins")
    fig.suptitle(f"{_fig_title(fig_label)} style: wave frequencies, raw (left) and executed "
                 f"(right) -- {condition}")
    return _save(fig, Path(out_dir) / f"{fig_label}_fins_{condition}.png")


def plot_reward(runs: Mapping[str, Episodes], scenario: Scenario, condition: str,
                out_dir: str | os.PathLike) -> Path:
    """Eq. 7's reward per control step over time, one panel per controller, one line per start."""
    cols = len(runs)
    fig, axes = plt.subplots(1, cols, figsize=(4.6 * cols, 3.6), sharey=True, squeeze=False, layout="constrained")
    for c, (label, ep) in enumerate(runs.items()):
        ax = axes[0, c]
        for j, i in enumerate(_first_repeat(ep)):
            n = _valid(ep, i)
            ax.plot(_time(ep, i, with_start=False), ep.traj["reward"][i, :n].squeeze(-1).numpy(),
                    color=START_COLORS[j % len(START_COLORS)], lw=1.1, label=_start_label(ep, i))
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        ax.set_title(label)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("reward per step (eq. 7) [-]")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig_label = scenario.figure("reward")
    fig.suptitle(f"{_fig_title(fig_label)} style: reward over time -- {condition}")
    return _save(fig, Path(out_dir) / f"{fig_label}_reward_{condition}.png")


def plot_bars(results: Mapping[str, list[dict]], condition: str, out_dir: str | os.PathLike,
              max_steps: int = 200) -> Path:
    """Fig. 7(c-d) layout: cumulative reward and control steps per controller, grouped by start.
    ``results``: controller label -> its ``per_start`` rows. Control steps are the mean of the
    reached repeats, labelled "k/n" when some repeats never reached; a start that no repeat
    reached is censored: an empty hatched bar up to the episode length, never a 0-step bar."""
    labels = list(results)
    starts = [tuple(r["start_mm"]) for r in next(iter(results.values()))]
    x = np.arange(len(starts))
    w = 0.8 / max(len(labels), 1)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    censored_drawn = False
    for c, label in enumerate(labels):
        rows = {tuple(r["start_mm"]): r for r in results[label]}
        color = CONTROLLER_COLORS[c % len(CONTROLLER_COLORS)]
        xs = x + (c - (len(labels) - 1) / 2) * w
        rewards = [rows.get(s, {}).get("cumulative_reward", float("nan")) for s in starts]
        axes[0].bar(xs, np.nan_to_num(np.array(rewards, float)), w, color=color, label=label)
        for xi, s in zip(xs, starts, strict=True):
            r = rows.get(s, {})
            steps, reached, n = r.get("control_steps"), r.get("reached", 0), r.get("episodes", 0)
            if not reached or steps is None or not np.isfinite(steps):
                axes[1].bar(xi, max_steps, w, fill=False, hatch="//", edgecolor=color,
                            label="never reached (censored at the episode length)"
                            if not censored_drawn else None)
                censored_drawn = True
                continue
            axes[1].bar(xi, steps, w, color=color)
            if reached < n:
                axes[1].annotate(f"{reached}/{n}", (xi, steps), ha="center", va="bottom", fontsize=7)
    for ax, ylab in zip(axes, ("cumulative reward [-]", "control steps to reach [steps]"), strict=True):
        ax.set_xticks(x, [f"({a:.0f}, {b:.0f})" for a, b in starts])
        ax.set_xlabel("start position [mm]")
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7)
    if censored_drawn:
        axes[1].legend(fontsize=7)
    fig.suptitle(f"Fig. 7(c-d) style: total reward and control steps -- {condition}")
    return _save(fig, Path(out_dir) / f"fig07cd_cost_steps_{condition}.png")


def plot_condition(runs: Mapping[str, Episodes], scenario: Scenario, condition: str,
                   out_dir: str | os.PathLike, per_start: Mapping[str, list[dict]] | None = None,
                   episode: int = 0, tolerance_mm: float = 15.0,
                   center_mm: tuple[float, float] = (400.0, 0.0), max_steps: int = 200) -> list[Path]:
    """All the plots of one condition; returns the files written."""
    paths = [plot_paths(runs, scenario, condition, out_dir),
             plot_body(runs, scenario, condition, out_dir, tolerance_mm, center_mm),
             plot_fins(runs, scenario, condition, out_dir, episode),
             plot_reward(runs, scenario, condition, out_dir)]
    if per_start:
        paths.append(plot_bars(per_start, condition, out_dir, max_steps))
    return paths


__all__ = ["plot_bars", "plot_body", "plot_condition", "plot_fins", "plot_paths", "plot_reward"]
