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

import statistics
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from buv.bench.train import train_config
from buv.report.runs import read_metrics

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
        train(cfg, run_dir)
        m = read_metrics(Path(run_dir) / "metrics.csv")
    at, nan = m["frames"], np.full_like(m["frames"], np.nan)
    wall, success = m.get("perf/wall_time", nan), m.get("eval/success_rate", nan)
    logged = ~np.isnan(wall)  # the loop's clock, on the logger's rows
    hits = np.flatnonzero(success >= 1.0)
    if hits.size:
        solved_at = at[hits[0]]
        w = wall[logged & (at == solved_at)]
        return Outcome(float(solved_at), float(w[0]) if w.size else float("nan"), True)
    return Outcome(float(frames), float(wall[logged].max()) if logged.any() else float("nan"), False)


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


def censored_median(results: list[Outcome], field: str) -> tuple[float, bool]:
    """The median of ``field`` (``frames`` or ``seconds``) over seeds, a censored seed counted as
    never solving; (value, is_lower_bound): when most seeds are censored, the least value a
    censored seed ran to (its budget in frames, the seconds it ran)."""
    solved = [getattr(r, field) for r in results if r.solved]
    censored = [getattr(r, field) for r in results if not r.solved]
    if len(solved) * 2 > len(results):
        return statistics.median(solved + [float("inf")] * len(censored)), False
    return min(censored), True


def summarize(results: list[Outcome], baseline: list[Outcome] | None = None) -> dict[str, str]:
    """Median and range over seeds; censored seeds as ``>`` what they ran to (their frame budget,
    their seconds), never as a value (median only if most solved). ``x buv``: the median seconds
    over ``baseline``'s (a lower bound ``>`` when this method's median is censored)."""
    def col(field: str, fmt: str, unit: str = "") -> str:
        median, lower_bound = censored_median(results, field)
        if lower_bound:
            return f">{fmt.format(median)}{unit}"
        vals = sorted(getattr(r, field) for r in results if r.solved)
        censored = [getattr(r, field) for r in results if not r.solved]
        hi = f">{fmt.format(min(censored))}" if censored else fmt.format(vals[-1])
        return f"{fmt.format(median)} [{fmt.format(vals[0])}, {hi}]"

    k = sum(r.solved for r in results)
    row = {"solved": f"{k}/{len(results)}", "frames": col("frames", "{:,.0f}", " frames"),
           "seconds": col("seconds", "{:.0f}")}
    if baseline is not None:
        base, base_censored = censored_median(baseline, "seconds")
        mine, mine_censored = censored_median(results, "seconds")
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
    default = train_config(None, SOLVE_OVERRIDES)
    n = default.replay.n_steps
    base = [buv_time_to_solve(s, frames, extra) for s in seeds]
    rows = [{"method": f"buv (make train default: {default.algo.name.upper()} + PID + PER"
                       f"{f' + {n}-step returns' if n > 1 else ''})",
             **summarize(base, base)}]
    for algo in sb3_algos:
        for defaults, label in ((True, "SB3 defaults"), (False, "buv's nets/batch/gamma/lr")):
            res = [sb3_time_to_solve(algo, s, sb3_frames, defaults, extra) for s in seeds]
            rows.append({"method": f"SB3 {algo.upper()} ({label})",
                         **summarize(res, base)})
    return rows


def format_solve_rows(rows: list[dict]) -> str:
    lines = ["| method | seeds solved | frames to solve: median [min, max] | "
             "seconds: median [min, max] | x buv (seconds) |",
             "|---|---:|---:|---:|---:|"]
    lines += [f"| {r['method']} | {r['solved']} | {r['frames']} | {r['seconds']} | {r['x buv']} |"
              for r in rows]
    return "\n".join(lines)


__all__ = ["Outcome", "bench_solve", "buv_time_to_solve", "censored_median", "format_solve_rows",
           "sb3_time_to_solve", "summarize"]
