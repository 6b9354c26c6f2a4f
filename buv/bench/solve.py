"""``python -m buv.bench solve``: frames and seconds until the first evaluation that succeeds
from every start of the validation set (``eval/success_rate`` = 1), per method and seed.

``buv`` is ``make train``'s default run (``buv.train.train``; its evaluation every
``eval.interval_frames`` on the validation set of seeded random starts); Stable-Baselines3's
algorithms (``--sb3-algos``; by default every registry algorithm that SB3 also has: DDPG, TD3,
SAC) run on ``buv/Tracking-v0`` with SB3's defaults and with ``buv``'s settings
(``buv.bench.sb3``), evaluated by the same code on the same set (``buv.evaluation.run``) at the
same interval, the clock running through the
evaluations for both. A seed that never succeeds within the frame budget is censored: shown as
``>budget`` frames and ``>`` the seconds it ran, never averaged in; the median is reported only
when most seeds solved. ``x buv`` is a method's median seconds over ``buv``'s in the same run,
a lower bound (``>``) when the method's median is censored: the issue's goal is SB3's best
``x buv`` >= 3. SB3 may get a smaller frame budget than ``buv`` (``--sb3-frames``): it collects
one frame per update, so its frames cost several times ``buv``'s seconds.
"""

from __future__ import annotations

import csv
import statistics
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import torch

from buv.bench.train import train_config

SOLVE_OVERRIDES = ["logger=none", "logger.progress_bar=false", "checkpoint.enabled=false"]


class Outcome(NamedTuple):
    """One run of ``solve``: ``frames`` and ``seconds`` at its first all-success evaluation, or,
    when ``solved`` is False (censored), the budget's frames and the seconds it ran for."""

    frames: float
    seconds: float
    solved: bool


def buv_time_to_solve(seed: int, frames: int, overrides: list[str] = ()) -> Outcome:
    """``make train``'s first evaluation with success rate 1 within ``frames``, or censored."""
    from buv.train import train

    base = train_config(None, [*SOLVE_OVERRIDES, *overrides])
    cfg = train_config(None, [*SOLVE_OVERRIDES, *overrides, f"seed={seed}",
                                f"total_frames={frames}",
                                f"logger.interval_frames={base.eval.interval_frames}"])
    with tempfile.TemporaryDirectory(prefix="buv-solve-") as run_dir:
        t0 = time.perf_counter()
        train(cfg, run_dir)
        elapsed = time.perf_counter() - t0
        with (Path(run_dir) / "metrics.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
    wall = {r["frames"]: float(r["perf/wall_time"]) for r in rows if r.get("perf/wall_time")}
    for r in rows:
        if r.get("eval/success_rate") and float(r["eval/success_rate"]) >= 1.0:
            return Outcome(float(r["frames"]), wall.get(r["frames"], float("nan")), True)
    return Outcome(float(frames), elapsed, False)


class _SB3Policy:
    """A TensorDict policy over an SB3 model's deterministic action, for buv's evaluation."""

    def __init__(self, model):
        self.model = model

    def __call__(self, td):
        action, _ = self.model.predict(td.get("observation").cpu().numpy(), deterministic=True)
        return td.set("action", torch.as_tensor(action, dtype=torch.float32))


def sb3_time_to_solve(algo: str, seed: int, frames: int, defaults: bool,
                      overrides: list[str] = ()) -> Outcome:
    """SB3's first evaluation with success rate 1 within ``frames``, or censored."""
    from stable_baselines3.common.callbacks import BaseCallback

    from buv import evaluation
    from buv.bench.sb3 import sb3_model
    from buv.seeding import RunSeeds

    cfg = train_config(algo, [*SOLVE_OVERRIDES, *overrides, f"seed={seed}"])
    torch.set_num_threads(1)
    every, hold_min = cfg.eval.interval_frames, cfg.eval.hold_min
    val_cfg, val_seed = evaluation.random_starts(cfg.env), RunSeeds(seed).seed("validation")
    found: list[Outcome] = []
    t0 = time.perf_counter()

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % every:
                return True
            _, m = evaluation.run(_SB3Policy(self.model), val_cfg, cfg.eval.validation_starts,
                                  val_seed, hold_min=hold_min)
            if bool(m["success"].all()):
                found.append(Outcome(float(self.num_timesteps), time.perf_counter() - t0, True))
                return False
            return True

    model = sb3_model(cfg, seed=seed, defaults=defaults)
    model.learn(frames, callback=Evaluate())
    return found[0] if found else Outcome(float(frames), time.perf_counter() - t0, False)


def median_seconds(results: list[Outcome]) -> tuple[float, bool]:
    """The median seconds to solve, censored seeds counted as never; (value, is_lower_bound):
    when the median falls on a censored seed, the least time a censored seed ran for."""
    solved = sorted(r.seconds for r in results if r.solved)
    censored = [r.seconds for r in results if not r.solved]
    if len(solved) * 2 > len(results):
        return statistics.median(solved + [float("inf")] * len(censored)), False
    return min(censored), True


def summarize(results: list[Outcome], budget: int, baseline: list[Outcome] | None = None) -> dict[str, str]:
    """Median and range over seeds; censored seeds as ``>budget`` frames and ``>`` the seconds
    they ran (median only if most solved). ``x buv``: the median seconds over ``baseline``'s
    (a lower bound ``>`` when this method's median is censored)."""
    solved = [r for r in results if r.solved]
    n, k = len(results), len(solved)
    least_censored = min((r.seconds for r in results if not r.solved), default=None)

    def col(i: int, fmt: str) -> str:
        if k * 2 <= n:
            return f">{budget:,} frames" if i == 0 else f">{least_censored:.0f}"
        vals = sorted(r[i] for r in solved)
        padded = vals + [float("inf")] * (n - k)
        hi = fmt.format(vals[-1]) if k == n else f">{budget:,}" if i == 0 else f">{least_censored:.0f}"
        return f"{fmt.format(statistics.median(padded))} [{fmt.format(vals[0])}, {hi}]"

    row = {"solved": f"{k}/{n}", "frames": col(0, "{:,.0f}"), "seconds": col(1, "{:.0f}")}
    if baseline is not None:
        base, base_censored = median_seconds(baseline)
        mine, mine_censored = median_seconds(results)
        row["x buv"] = ("n/a" if base_censored
                        else f"{'>' if mine_censored else ''}{mine / base:.1f}")
    return row


def bench_solve(seeds: list[int], frames: int, sb3_algos: list[str] = (),
                eval_every: int | None = None, overrides: list[str] = (),
                sb3_frames: int | None = None) -> list[dict]:
    """One row for ``make train``'s default and two per SB3 algorithm in ``sb3_algos``;
    ``eval_every`` [frames] overrides ``eval.interval_frames`` for all, ``overrides`` (Hydra
    syntax) change the config of every method (SB3: its env and eval); ``sb3_frames``: SB3's
    budget (default ``frames``)."""
    extra = [*overrides, *([] if eval_every is None else [f"eval.interval_frames={eval_every}"])]
    sb3_frames = frames if sb3_frames is None else sb3_frames
    default = train_config(None, SOLVE_OVERRIDES).algo.name
    base = [buv_time_to_solve(s, frames, extra) for s in seeds]
    rows = [{"method": f"buv (make train default: {default.upper()} + PID + PER)",
             **summarize(base, frames, base)}]
    for algo in sb3_algos:
        for defaults, label in ((True, "SB3 defaults"), (False, "buv's nets/batch/gamma/lr")):
            res = [sb3_time_to_solve(algo, s, sb3_frames, defaults, extra) for s in seeds]
            rows.append({"method": f"SB3 {algo.upper()} ({label})",
                         **summarize(res, sb3_frames, base)})
    return rows


def format_solve_rows(rows: list[dict]) -> str:
    lines = ["| method | seeds solved | frames to solve: median [min, max] | "
             "seconds: median [min, max] | x buv (seconds) |",
             "|---|---:|---:|---:|---:|"]
    lines += [f"| {r['method']} | {r['solved']} | {r['frames']} | {r['seconds']} | {r['x buv']} |"
              for r in rows]
    return "\n".join(lines)


__all__ = ["Outcome", "bench_solve", "buv_time_to_solve", "format_solve_rows", "median_seconds",
           "sb3_time_to_solve", "summarize"]
