"""Evaluation-only studies: a grid of conditions x controllers rolled out once, one row per episode,
and the tables recomputed from those rows alone.

A study (``buv.experiments.table3``, ``buv.experiments.gompertz``) is a list of ``Condition``s
(a scenario with extra env overrides, the shaping on or off, a start set) and of ``Unit``s (a
controller of a group: the trained policies of several seeds form the group ``policy``, each PID is
its own group). ``run_study`` rolls every (condition, unit) out as one batched env of all its
episodes (``buv.evaluation.run``), every one of them on an env seeded with the same
``RunSeeds(seed).seed("episodes")``: every controller of every condition sees the same starts and
the same disturbance draws (the event clocks draw the same uniforms whatever the probability, the
noise the same standard normals whatever the std), so episode ``i`` of one row is paired with
episode ``i`` of every other. It writes into ``out``:

  episodes.csv  one row per episode: the condition's columns, the controller (group), the unit,
                the policy seed, the start, the repeat, every ``buv.evaluation.episode_metrics``
                value and the fin-command ``smoothness`` values
  study.json    the study's full config: its kind, the grid, the controllers (checkpoints, their
                run dirs and training seeds, the PIDs' gains), the eval seed, the comparison
                and its bootstrap, the git commit, the wall time
  table.md      ``report_study(out)``: computed from episodes.csv and study.json only, so
                ``python -m buv.report <out>`` rebuilds it without a rollout

Comparisons (``study.json["comparison"]["kind"]``), each with a 95% CI from a two-level paired
bootstrap (``paired_bootstrap``: policy seeds resampled with replacement, and independently the
episodes, the same episode indices for both sides so pairs stay paired; percentile interval):

  policy_vs_baselines  (Table III) per condition, the policy group (pooled over its seeds) minus
                       each baseline group: success rate, cumulative reward, control steps (over
                       the pairs reached by both)
  treatment            (Gompertz) per condition and controller group, factor on minus off, unit by
                       unit and episode by episode
  gain_family          (``buv.experiments.pid_family``) every PID gain set against the first
                       baseline: issue 19's goal on every condition, the set chosen by it
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from buv import evaluation
from buv.experiments.checkpoint_args import CheckpointLoadError, expand_checkpoints
from buv.experiments.controllers import (
    Controller,
    load_checkpoint_controller,
)
from buv.experiments.outputs import episode_rows, json_safe, write_csv
from buv.experiments.scenarios import get_scenario
from buv.seeding import RunSeeds

__all__ = ["Condition", "StudyError", "Unit", "load_policies", "paired_bootstrap", "report_study",
           "run_study", "study_main", "study_parser"]

log = logging.getLogger("buv.experiments.studies")

STUDY_FILE, EPISODES_FILE, TABLE_FILE = "study.json", "episodes.csv", "table.md"
EPISODES_GZ = EPISODES_FILE + ".gz"  # a study of many controllers (run_study(compress=True))
POLICY = "policy"  # the group of the trained policies
START_SETS = ("fixed", "random")


class StudyError(ValueError):
    """A bad study request or study dir (the message says what is wrong)."""


@dataclass(frozen=True)
class Condition:
    """One cell of a study's grid.

    ``scenario``: a ``buv.experiments`` scenario name, ``overrides`` (dotted env keys) applied on
    top; ``starts``: ``fixed`` (the scenario's starts, ``episodes`` repeats of each) or ``random``
    (``episodes`` random starts inside the camera's view); ``max_steps``: None = the scenario's;
    ``columns``: what describes the condition in episodes.csv (schedule, std, ...).
    """

    name: str
    scenario: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    gompertz: bool = False
    starts: str = "fixed"
    episodes: int = 1
    max_steps: int | None = None
    columns: Mapping[str, Any] = field(default_factory=dict)

    def env_config(self, base):
        cfg = get_scenario(self.scenario).env_config(base, gompertz=self.gompertz,
                                                     max_steps=self.max_steps, extra=self.overrides)
        if self.starts == "random":
            return evaluation.random_starts(cfg), self.episodes
        return cfg, len(cfg.task.start.fixed_mm) * self.episodes

    def to_dict(self) -> dict:
        return {"name": self.name, "scenario": self.scenario, "overrides": dict(self.overrides),
                "gompertz": self.gompertz, "starts": self.starts, "episodes": self.episodes,
                "max_steps": self.max_steps or get_scenario(self.scenario).max_steps,
                **dict(self.columns)}


@dataclass
class Unit:
    """A controller of a group (``policy`` for a trained policy; ``policy_seed`` its training
    seed) -- the unit the bootstrap resamples within a group."""

    controller: Controller
    group: str
    policy_seed: int | None = None


def load_policies(checkpoints: str | Sequence[str], name: str = "best") -> list[Unit]:
    """The trained policies of ``checkpoints`` (run dirs, ``.pt`` files or sweep dirs, as
    ``buv.eval``'s ``checkpoint=``) as units of the group ``policy``, each labelled by its
    training seed. Fails before any rollout on a missing path, a dir without checkpoints, an
    unreadable checkpoint or two checkpoints of the same seed."""
    try:
        paths = expand_checkpoints(checkpoints)
        if not paths:
            raise StudyError("no checkpoint given: checkpoints=<run dir, .pt file or sweep dir>")
        ctls = [load_checkpoint_controller(p, name) for p in paths]
    except CheckpointLoadError as err:
        raise StudyError(str(err)) from err
    units = [Unit(c, POLICY, int(c.info["seed"])) for c in ctls]
    seeds = [u.policy_seed for u in units]
    if len(set(seeds)) != len(seeds):
        raise StudyError(f"checkpoints of the same training seed: {seeds} ({[str(p) for p in paths]}); "
                         "a study needs one checkpoint per policy seed")
    for u in units:
        u.controller.label = f"{POLICY}-s{u.policy_seed}"
    return units


def study_parser(name: str, doc: str) -> argparse.ArgumentParser:
    """The options every study takes (the policies, the output dir, the seed, the bootstrap);
    the study adds its own."""
    p = argparse.ArgumentParser(prog=f"python -m buv.experiments.{name}", description=doc.split("\n\n")[0])
    p.add_argument("--checkpoints", nargs="+", required=True,
                   help="trained policies, one per seed: run dirs, .pt files or a sweep dir")
    p.add_argument("--checkpoint-name", default="best", choices=("best", "last"),
                   help="which checkpoint of a run dir (best: best.pt, else last.pt)")
    p.add_argument("--out", required=True, help="output dir (episodes.csv, study.json, table.md)")
    p.add_argument("--seed", type=int, default=0, help="eval seed: env seed and bootstrap (0)")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (2000)")
    return p


def study_main(name: str, body: Callable[[], str]) -> int:
    """The command line of a study (``python -m buv.experiments.<name>``): run ``body`` (it
    checks its arguments, runs the study and returns its table); a bad request prints
    ``<name> error: ...`` and exits 2."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        table = body()
    except (StudyError, ValueError) as err:
        print(f"{name} error: {err}", file=sys.stderr)
        return 2
    log.info("%s", table)
    return 0


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return (head + ("-dirty" if dirty else "")) or None


@torch.no_grad()
def run_study(kind: str, conditions: Sequence[Condition], units: Sequence[Unit], out: str | Path,
              seed: int, comparison: Mapping[str, Any], config: Mapping[str, Any] | None = None,
              hold_min: float = evaluation.HOLD_MIN, compress: bool = False) -> str:
    """Roll every (condition, unit) out, write episodes.csv, study.json and table.md into ``out``
    (module docstring); returns the table (markdown). ``comparison``: ``{"kind": ..., ...}`` as
    ``report_study`` reads it; ``config``: the entry point's options, recorded. ``compress``
    writes the episodes gzipped (``episodes.csv.gz``), for a study too large to commit as text."""
    for c in conditions:
        if c.starts not in START_SETS:
            raise StudyError(f"condition {c.name}: starts={c.starts!r}; one of {START_SETS}")
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env_seed = RunSeeds(seed).seed("episodes")
    rows: list[dict] = []
    for cond in conditions:
        for u in units:
            env_cfg, n = cond.env_config(u.controller.base_env)
            policy, transforms = u.controller.build(env_cfg)
            ep, m = evaluation.run(policy, env_cfg, n, env_seed, hold_min=hold_min,
                                   transforms=transforms)
            m.update(evaluation.smoothness(ep))
            rows.extend(episode_rows(
                ep, m, condition=cond.name, **dict(cond.columns), gompertz=cond.gompertz,
                controller=u.group, unit=u.controller.label,
                policy_seed="" if u.policy_seed is None else u.policy_seed))
        log.info("%s: %d controllers x %d episodes (%.0f s)", cond.name, len(units), n,
                 time.perf_counter() - t0)
    for stale in (EPISODES_FILE, EPISODES_GZ):  # one episodes file per study dir
        (out / stale).unlink(missing_ok=True)
    write_csv(out / (EPISODES_GZ if compress else EPISODES_FILE), rows)
    study = {
        "kind": kind,
        "seed": seed,
        "env_seed": env_seed,
        "hold_min": hold_min,
        "comparison": dict(comparison),
        "conditions": [c.to_dict() for c in conditions],
        "controllers": [{"unit": u.controller.label, "group": u.group, "policy_seed": u.policy_seed,
                         "kind": u.controller.kind, **_controller_info(u.controller)} for u in units],
        "config": dict(config or {}),
        "git_commit": _git_commit(),
        "torch": torch.__version__,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    (out / STUDY_FILE).write_text(json.dumps(json_safe(study), indent=2, allow_nan=False) + "\n")
    table = report_study(out)
    (out / TABLE_FILE).write_text(table)
    return table


def _controller_info(c: Controller) -> dict:
    if c.kind == "pid":
        return {"gains": c.info["gains"]}
    return {k: c.info.get(k) for k in ("checkpoint", "run_dir", "algo", "supervision", "seed", "frames")}


# --- statistics ------------------------------------------------------------------------------------
def paired_bootstrap(d: np.ndarray, rng: np.random.Generator, resamples: int,
                     confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean of the paired differences ``d`` [units, episodes] (NaN = no pair: ignored) and its
    percentile interval: each resample draws the units with replacement and, independently, the
    episode indices with replacement (the same indices for every unit). One unit (a PID) leaves
    only the episode level."""
    d = np.asarray(d, dtype=float)
    est = float(np.nanmean(d)) if np.isfinite(d).any() else math.nan
    if not math.isfinite(est):
        return est, math.nan, math.nan
    s, n = d.shape
    units = rng.integers(0, s, size=(resamples, s))
    eps = rng.integers(0, n, size=(resamples, n))
    sample = d[units[:, :, None], eps[:, None, :]]  # [B, s, n]
    ok = np.isfinite(sample)
    cnt = ok.sum((1, 2))
    means = np.where(ok, sample, 0.0).sum((1, 2)) / np.maximum(cnt, 1)
    means = means[cnt > 0]
    a = (1 - confidence) / 2
    lo, hi = np.quantile(means, [a, 1 - a])
    return est, float(lo), float(hi)


def _unit_means(d: np.ndarray) -> np.ndarray:
    """[units] each unit's mean over its finite entries of ``d`` [units, episodes] (NaN if none)."""
    ok = np.isfinite(d)
    return np.where(ok.any(1), np.where(ok, d, 0.0).sum(1) / np.maximum(ok.sum(1), 1), math.nan)


def _matrix(df: pd.DataFrame, metric: str) -> np.ndarray:
    """[units, episodes] of ``metric`` (rows: ``unit``, columns: ``episode``)."""
    return df.pivot(index="unit", columns="episode", values=metric).to_numpy(dtype=float)


def _sign(lo: float, hi: float) -> int:
    """+1 / -1 where the interval excludes 0 above / below, else 0."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0
    return 1 if lo > 0 else -1 if hi < 0 else 0


# --- the report ------------------------------------------------------------------------------------
def _num(v, fmt: str = "{:.2f}") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def _ci(est, lo, hi, fmt: str = "{:+.2f}") -> str:
    return f"{_num(est, fmt)} [{_num(lo, fmt)}, {_num(hi, fmt)}]"


def episodes_file(out: Path) -> Path:
    """The study dir's episodes file: ``episodes.csv`` or, gzipped, ``episodes.csv.gz``."""
    f = out / STUDY_FILE
    found = [p for p in (out / EPISODES_FILE, out / EPISODES_GZ) if p.is_file()]
    if not f.is_file() or not found:
        missing = STUDY_FILE if not f.is_file() else EPISODES_FILE
        raise StudyError(f"{out}: no {missing}: not a study dir (python -m buv.experiments.table3 "
                         "or .gompertz writes one)")
    if len(found) > 1:
        raise StudyError(f"{out}: both {EPISODES_FILE} and {EPISODES_GZ}: a study has one "
                         "episodes file; remove the stale one")
    return found[0]


def _read(out: Path) -> tuple[dict, pd.DataFrame]:
    e = episodes_file(out)
    study = json.loads((out / STUDY_FILE).read_text())
    df = pd.read_csv(e)
    for k in ("reached", "success", "lost", "gompertz"):
        df[k] = df[k].astype(str).str.lower().eq("true")
    return study, df


def _group_summary(g: pd.DataFrame, extra: Sequence[tuple[str, str, str]]) -> list[str]:
    """Cells of one controller group in one condition: success [Wilson], reached, never reached,
    control steps of the reached episodes, means, and (several units) the per-unit ranges."""
    n, k, r = len(g), int(g["success"].sum()), int(g["reached"].sum())
    lo, hi = evaluation.wilson_interval(k, n)
    steps = g.loc[g["reached"], "control_steps"]
    per = g.groupby("unit")
    cells = [f"{k / n:.2f} [{lo:.2f}, {hi:.2f}] ({k}/{n})", f"{r}/{n}", f"{n - r} of {n}",
             _num(steps.mean() if len(steps) else math.nan, "{:.1f}"),
             _num(g["cumulative_reward"].mean(), "{:.1f}"), _num(g["hold_fraction"].mean()),
             str(int(g["lost"].sum()))]
    cells += [_num(g[key].mean(), fmt) for key, _, fmt in extra]
    if per.ngroups > 1:
        s, c = per["success"].mean(), per["cumulative_reward"].mean()
        cells.append(f"success {s.min():.2f} to {s.max():.2f}, reward {c.min():.1f} to {c.max():.1f}")
    else:
        cells.append("")
    return cells


def _summary_table(df: pd.DataFrame, keys: Sequence[str], extra: Sequence[tuple[str, str, str]]
                   ) -> list[str]:
    head = ["condition", *(k for k in keys if k != "condition"), "controller", "success [95% Wilson]",
            "reached", "never reached", "control steps (reached)", "cum. reward", "hold", "lost",
            *(h for _, h, _ in extra), "per-seed range"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, g in df.groupby(list(keys), sort=False):
        key = key if isinstance(key, tuple) else (key,)
        for ctl, h in g.groupby("controller", sort=False):
            lines.append("| " + " | ".join([*map(str, key), ctl, *_group_summary(h, extra)]) + " |")
    return lines


def _policy_vs_baselines(study: dict, df: pd.DataFrame) -> list[str]:
    comp = study["comparison"]
    rng = RunSeeds(int(comp.get("bootstrap_seed", 0))).numpy_generator("study.bootstrap")
    reps = int(comp.get("resamples", 2000))
    baselines = [b for b in comp["baselines"] if b in set(df["controller"])]
    if POLICY not in set(df["controller"]) or not baselines:
        return ["No comparison: the study has no policy group or no baseline."]
    lines = ["## Policy minus each PID", "",
             f"Difference of means, policy (pooled over its {df.loc[df.controller == POLICY, 'unit'].nunique()} "
             "seeds) minus the PID, on the same episodes (same starts and disturbance draws), with "
             f"a 95% two-level paired bootstrap CI ({reps} resamples: policy seeds and episodes "
             "resampled). Control steps: over the episode pairs reached by both (k pairs). "
             "Per-seed: the range over the policy seeds of the seed's own difference. Reading: "
             "'PID worse' where the success or reward CI is above 0 and neither is below, "
             "'PID better' the reverse, 'mixed' both, '-' neither.", "",
             "| condition | vs | d success [95% CI] | d cum. reward [95% CI] | per-seed d reward | "
             "d control steps [95% CI] (pairs) | reading |", "|" + "---|" * 7]
    readings: dict[str, dict[str, str]] = {}
    for cond, g in df.groupby("condition", sort=False):
        pol = g[g.controller == POLICY]
        for b in baselines:
            base = g[g.controller == b]
            row, signs = [], []
            for metric in ("success", "cumulative_reward", "control_steps"):
                x, y = _matrix(pol, metric), _matrix(base, metric)
                d = x - y  # [seeds, episodes] - [1, episodes]
                est, lo, hi = paired_bootstrap(d, rng, reps)
                row.append((est, lo, hi, d))
                signs.append(_sign(lo, hi))
            (s, c, st) = row
            per_seed = _unit_means(c[3])
            pairs = int(np.isfinite(st[3]).sum())
            up, down = signs[0] > 0 or signs[1] > 0, signs[0] < 0 or signs[1] < 0
            reading = "mixed" if up and down else "PID worse" if up else "PID better" if down else "-"
            readings.setdefault(cond, {})[b] = reading
            lines.append(f"| {cond} | {b} | {_ci(*s[:3])} | {_ci(*c[:3], '{:+.1f}')} | "
                         f"{per_seed.min():+.1f} to {per_seed.max():+.1f} | "
                         f"{_ci(*st[:3], '{:+.1f}')} ({pairs}) | {reading} |")
    lines += ["", "## Verdict", ""]
    ref = comp.get("reference")
    if ref in readings:
        lines.append(f"Undisturbed reference ({ref}; deterministic: the repeats of a start are "
                     "copies, so its CIs are those of the starts): " + ", ".join(
            f"{b}: {v}" for b, v in readings.pop(ref).items()) + ".")
    every = [c for c, r in readings.items() if all(v == "PID worse" for v in r.values())]
    some = {c: [b for b, v in r.items() if v == "PID worse"] for c, r in readings.items()}
    some = {c: bs for c, bs in some.items() if bs and c not in every}
    against = {c: [b for b, v in r.items() if v in ("PID better", "mixed")] for c, r in readings.items()}
    against = {c: bs for c, bs in against.items() if bs}
    none = [c for c in readings if c not in every and c not in some]
    lines.append("The paper's pattern (under disturbance the PID clearly worse than the policy) is "
                 f"reproduced against every PID in: {', '.join(every) or 'no condition'}.")
    if some:
        lines.append("Against some PIDs only in: " + "; ".join(
            f"{c} ({', '.join(bs)})" for c, bs in some.items()) + ".")
    lines.append(f"Not reproduced against any PID in: {', '.join(none) or 'no condition'}.")
    if against:
        lines.append("The PID is better or mixed in: " + "; ".join(
            f"{c} ({', '.join(bs)})" for c, bs in against.items()) + ".")
    return lines


LINE_SUCCESS_GOAL = 0.8  # issue 19: the policy succeeds on the line target from >= 80% of the starts


def _seed_goal(study: dict, df: pd.DataFrame) -> list[str]:
    """Per policy seed and condition: the policy's mean cumulative reward and success rate beside
    the first baseline's (the goal's bar) on the same episodes, and whether it meets the goal of
    ``buv.experiments.section7`` (reward >= and success >= the baseline's; on ``line`` success
    >= ``LINE_SUCCESS_GOAL``; on ``random_walk`` a lower mean tracking error); then, against each
    further baseline, how many seeds meet the same goal. The goal is stated on the unshaped
    conditions (issue 19: every scenario of ``scenarios=all``): those with eq. 21's shaping on are
    left out of it (their differences are in the policy-minus-PID table)."""
    base, *others = study["comparison"]["baselines"]
    if "gompertz" in df:
        df = df[~df["gompertz"].astype(bool)]
    lines = ["## The goal per policy seed", "",
             f"Each seed's policy against {base} on the same episodes: mean cumulative reward, "
             "success rate, and (random walk) the mean tracking error from the first reach on "
             f"[mm] (over the reached episodes). 'meets': reward >= and success >= {base}'s; on "
             f"the line target also success >= {LINE_SUCCESS_GOAL:.0%}; on the random walk also "
             f"an error below {base}'s. The conditions with eq. 21's shaping on are not in the "
             "goal (it is stated on `scenarios=all`).", "",
             f"| condition | seed | reward | {base} reward | success | {base} success | "
             f"err mean [mm] | {base} err mean [mm] | meets |", "|" + "---|" * 9]
    rows, summary = _goal_against(df, base)
    lines += [*rows, "", f"Goal met {summary}"]
    lines += [f"Against {other}: goal met {_goal_against(df, other)[1]}"
              for other in others if other in set(df["controller"])]
    return lines


def meets_goal(scenario: str, mine: tuple[float, float, float], ref: tuple[float, float, float]
               ) -> bool:
    """Issue 19's goal on one condition of ``scenario``: ``mine`` and ``ref`` are (mean cumulative
    reward, success rate, mean tracking error over the reached episodes [mm]); reward and success
    at least the reference's, on ``line`` success >= ``LINE_SUCCESS_GOAL``, on ``random_walk`` an
    error below the reference's."""
    (pr, ps, pe), (rr, rs, re) = mine, ref
    ok = pr >= rr and ps >= rs
    if scenario == "line":
        ok = ok and ps >= LINE_SUCCESS_GOAL
    if scenario == "random_walk":
        ok = ok and math.isfinite(pe) and pe < re
    return ok


def _means(g: pd.DataFrame) -> tuple[float, float, float]:
    """(mean cumulative reward, success rate, mean tracking error over the reached episodes)."""
    return (g["cumulative_reward"].mean(), g["success"].mean(),
            g.loc[g.reached, "err_mean_mm"].mean())


def _gain_family(study: dict, df: pd.DataFrame) -> list[str]:
    """(``buv.experiments.pid_family``) every gain set against the baseline on the same
    episodes: the reward difference per condition, the line's success, the random walk's error,
    whether it meets issue 19's goal (``meets_goal``) on every condition, and the chosen set: of
    those that meet it, the one whose worst reward difference over the conditions is largest."""
    base = study["comparison"]["baselines"][0]
    conds = list(dict.fromkeys(df["condition"]))
    scen = {c: str(df.loc[df.condition == c, "scenario"].iloc[0]) for c in conds}
    ref = {c: _means(df[(df.condition == c) & (df.controller == base)]) for c in conds}
    rows = []
    for ctl in dict.fromkeys(df["controller"]):
        m = {c: _means(df[(df.condition == c) & (df.controller == ctl)]) for c in conds}
        d = [m[c][0] - ref[c][0] for c in conds]
        ok = all(meets_goal(scen[c], m[c], ref[c]) for c in conds)
        extra = [f"{m[c][1]:.2f}" for c in conds if scen[c] == "line"]
        extra += [_num(m[c][2], "{:.1f}") for c in conds if scen[c] == "random_walk"]
        rows.append((ok, min(d), ctl, d, extra))
    rows.sort(key=lambda r: (not r[0], -r[1]))
    head = [f"d {c}" for c in conds]
    head += [f"{c} success" for c in conds if scen[c] == "line"]
    head += [f"{c} err mean [mm]" for c in conds if scen[c] == "random_walk"]
    lines = [f"## Each gain set against {base}", "",
             f"Mean cumulative reward minus {base}'s on the same episodes, per condition; 'meets': "
             f"issue 19's goal against {base} on every condition (reward and success at least "
             f"its own, on the line success >= {LINE_SUCCESS_GOAL:.0%}, on the random walk a lower "
             "mean tracking error). Sorted: the sets that meet it first, then by the worst "
             "reward difference.", "",
             f"| gains | {' | '.join(head)} | worst d | meets |", "|" + "---|" * (len(head) + 3)]
    lines += [f"| {ctl} | {' | '.join(f'{x:+.1f}' for x in d)} | {' | '.join(extra)} | "
              f"{worst:+.1f} | {'yes' if ok else 'no'} |" for ok, worst, ctl, d, extra in rows]
    chosen = [r for r in rows if r[0] and r[2] != base]
    lines += ["", f"Chosen: **{chosen[0][2]}** (meets the goal against {base}; worst reward "
              f"difference {chosen[0][1]:+.1f})." if chosen else
              f"Chosen: none (no gain set meets the goal against {base})."]
    return lines


def _goal_against(df: pd.DataFrame, base: str) -> tuple[list[str], str]:
    """The per-seed rows of ``_seed_goal`` against the baseline ``base`` and the words that
    count the seeds meeting the goal on every condition ("on every condition by k of n seeds...")."""
    pol, ref = df[df.controller == POLICY], df[df.controller == base]
    rows: list[str] = []
    met: dict[int, list[str]] = {}
    for cond, g in pol.groupby("condition", sort=False):
        r = ref[ref.condition == cond]
        rr, rs = r["cumulative_reward"].mean(), r["success"].mean()
        re = r.loc[r.reached, "err_mean_mm"].mean()
        scenario = str(g["scenario"].iloc[0]) if "scenario" in g else cond
        for seed, h in g.groupby("policy_seed", sort=True):
            pr, ps = h["cumulative_reward"].mean(), h["success"].mean()
            pe = h.loc[h.reached, "err_mean_mm"].mean()
            ok = meets_goal(scenario, (pr, ps, pe), (rr, rs, re))
            if not ok:
                met.setdefault(int(seed), []).append(cond)
            rows.append(f"| {cond} | {int(seed)} | {pr:.1f} | {rr:.1f} | {ps:.2f} | {rs:.2f} | "
                        f"{_num(pe, '{:.1f}')} | {_num(re, '{:.1f}')} | {'yes' if ok else 'no'} |")
    seeds = sorted(int(s) for s in pol["policy_seed"].unique())
    summary = ("on every condition by "
               f"{sum(s not in met for s in seeds)} of {len(seeds)} seeds"
               + ("." if not met else "; missed: " + "; ".join(
                   f"seed {s}: {', '.join(c)}" for s, c in sorted(met.items())) + "."))
    return rows, summary


SMOOTHNESS = (("tv_per_step", "TV / step", "{:.3f}"), ("reversals_per_step", "reversals / step", "{:.3f}"),
              ("saturated_fraction", "saturated", "{:.3f}"))


def _treatment(study: dict, df: pd.DataFrame) -> list[str]:
    comp = study["comparison"]
    factor = comp["factor"]
    rng = RunSeeds(int(comp.get("bootstrap_seed", 0))).numpy_generator("study.bootstrap")
    reps = int(comp.get("resamples", 2000))
    metrics = [*((k, h, "{:+.3f}") for k, h, _ in SMOOTHNESS), ("success", "success", "{:+.2f}"),
               ("cumulative_reward", "cum. reward", "{:+.1f}"),
               ("control_steps", "control steps (pairs reached both)", "{:+.1f}")]
    lines = [f"## {factor} on minus off", "",
             f"Per condition and controller, the paired difference (on - off, same unit, same "
             f"episode), with a 95% two-level paired bootstrap CI ({reps} resamples: units -- policy "
             "seeds -- and episodes resampled; the PID is one unit: episodes only). Per-seed: the "
             "range over the policy seeds of the seed's own mean difference. Reading: 'lower'/"
             "'higher' where the CI excludes 0.", "",
             "| condition | controller | metric | off | on | d (on - off) [95% CI] | per-seed d | "
             "reading |", "|" + "---|" * 8]
    verdicts = []
    for (cond, ctl), g in df.groupby(["condition", "controller"], sort=False):
        off, on = g[~g[factor]], g[g[factor]]
        if off.empty or on.empty:
            continue
        signs = {}
        for key, head, fmt in metrics:
            x, y = _matrix(on, key), _matrix(off, key)
            d = x - y
            est, lo, hi = paired_bootstrap(d, rng, reps)
            signs[key] = _sign(lo, hi)
            per = _unit_means(d)
            per = per[np.isfinite(per)]
            per_txt = f"{_num(per.min(), fmt)} to {_num(per.max(), fmt)}" if len(d) > 1 and len(per) else ""
            if key == "control_steps":
                extra = f" ({int(np.isfinite(d).sum())})"
                off_txt = f"{_num(off.loc[off.reached, key].mean(), '{:.1f}')} ({int(off.reached.sum())}/{len(off)})"
                on_txt = f"{_num(on.loc[on.reached, key].mean(), '{:.1f}')} ({int(on.reached.sum())}/{len(on)})"
            else:
                extra = ""
                off_txt, on_txt = _num(off[key].mean(), fmt.replace("+", "")), _num(on[key].mean(), fmt.replace("+", ""))
            reading = {1: "higher", -1: "lower", 0: "-"}[signs[key]]
            lines.append(f"| {cond} | {ctl} | {head} | {off_txt} | {on_txt} | {_ci(est, lo, hi, fmt)}"
                         f"{extra} | {per_txt} | {reading} |")
        tv, rev = signs["tv_per_step"], signs["reversals_per_step"]
        claim = ("smoother" if tv < 0 and rev <= 0 else "rougher" if tv > 0 or rev > 0
                 else "no clear change")
        cost = [k for k, bad in (("success", -1), ("cumulative_reward", -1), ("control_steps", 1))
                if signs[k] == bad]
        word = {1: "higher", -1: "lower", 0: "no clear change"}
        verdicts.append(f"- {cond}, {ctl}: **{claim}** (TV {word[tv]}, reversals {word[rev]}); "
                        f"cost: {', '.join(cost) + ' worse' if cost else 'none significant'}.")
    return lines + ["", "## Verdict", "",
                    "The claim (the shaping makes the fin commands smoother) holds for a condition "
                    "and controller where the TV per step is lower with the shaping and the "
                    "reversals per step are not higher ('smoother'); 'rougher' where either is "
                    "higher. Cost: success, cumulative reward or control steps significantly worse "
                    "with the shaping.", "", *verdicts]


COMPARISONS = {"policy_vs_baselines": _policy_vs_baselines, "treatment": _treatment,
               "gain_family": _gain_family}


def report_study(out: str | Path) -> str:
    """table.md of the study dir ``out``, computed from its episodes file and study.json alone."""
    out = Path(out)
    study, df = _read(out)
    comp = study.get("comparison", {}).get("kind")
    if comp not in COMPARISONS:
        raise StudyError(f"{out / STUDY_FILE}: comparison kind {comp!r}; one of {sorted(COMPARISONS)}")
    keys = list(study["comparison"].get("keys", ["condition"]))
    extra = SMOOTHNESS if study["comparison"].get("smoothness") else ()
    seeds = sorted({int(s) for s in df["policy_seed"].dropna()})
    lines = [f"# Study: {study['kind']}", "",
             f"Eval seed {study['seed']} (env seed {study['env_seed']}: every controller on the same "
             f"episodes); policy seeds {seeds or '-'}; git {study.get('git_commit')}; rollouts "
             f"{study.get('wall_time_s')} s. Built from {episodes_file(out).name} by "
             "`buv.experiments.studies.report_study` (`python -m buv.report <this dir>`).", "",
             "Success: reached, held (>= "
             f"{study['hold_min']} of the steps from the first entry on) and never lost, with its "
             "95% Wilson interval over the episodes (the policy's pooled over its seeds). Control "
             "steps: the mean over the reached episodes only, beside how many never reached "
             "(censored: never averaged in). Definitions: `buv/evaluation.py`.", "",
             *_summary_table(df, keys, extra), "", *COMPARISONS[comp](study, df)]
    if study["comparison"].get("seed_goal"):
        lines += ["", *_seed_goal(study, df)]
    return "\n".join(lines) + "\n"
