"""``python -m buv.bench train``: where a gradient update's time goes, per algorithm, in one run.

For every algorithm of the registry (``buv.algorithms.ALGORITHMS``), on ``make train``'s own
configuration (``buv/conf/config.yaml`` with ``algo=<name>``), the rows measure:

- ``floor``: the plain-torch update of that algorithm (``buv.bench.floor``) on the same nets,
  batch, optimizers and target periods -- what an update costs with nothing around it;
- ``update``: ``buv``'s ``Learner.update`` alone, on one prioritized replay sample;
- ``sample+update+prio``: ``rb.sample()``, the update and ``rb.update_tensordict_priority``, the
  inner loop of ``buv.train`` on a filled prioritized buffer;
- ``loop``: ``buv.train.train`` itself (collector, replay, updates, logging; no evaluation, no
  checkpoints) after its warm-up frames: updates/s and frames/s;
- ``SB3``: Stable-Baselines3's same algorithm on ``buv/Tracking-v0`` with the same nets, batch,
  gamma and learning rates, one update per env step (``buv.bench.sb3``; needs ``.[bench]``).

``x floor`` = update / floor (1 = no overhead); ``x SB3`` = loop updates/s / SB3 updates/s, the
median over ``PAIRS`` loop / SB3 pairs measured in turn (``loop_and_sb3``), ``x SB3 range`` the
pairs' smallest and largest ratio.

The floor, update and sample+update+prio rows are measured together: in turn, in ``ROUNDS``
chunks each, on the CPU as this thread's CPU time (``time.thread_time``), and each row's figure
is the median chunk. Two wall-clock rates taken one after the other moved ``x floor`` by 0.2
between runs on a shared machine (docs/performance.md, "TorchRL's losses against their floors"):
another process's time is not in this thread's CPU time, and a slow spell of the machine falls on
every row of the round alike. The loop and SB3 rows are CPU time too, in turn (both run in this
thread): measured once each, one after the other on the wall clock, their ratio moved between
quiet runs by as much as the goal's margin (docs/performance.md, "What the ``train`` columns are").
On a GPU (``--set device=cuda``) buv's rows are timed by the wall clock between two
synchronisations, since the CPU's time says nothing of the kernels'.
"""

from __future__ import annotations

import csv
import math
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch
from tensordict import TensorDict


def train_config(algo: str | None, overrides: list[str] = ()):
    """``make train``'s config for ``algo`` (None: its default algorithm), composed by Hydra from
    ``buv/conf/``, plus ``overrides``."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from buv.conf import CONFIG_MODULE
    from buv.config import load_config

    GlobalHydra.instance().clear()
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        algo_override = [] if algo is None else [f"algo={algo}"]
        cfg = compose(config_name="config", overrides=[*algo_override, *overrides])
    return load_config(cfg)


def device_clock(device: str) -> Callable[[], float]:
    """The clock of buv's rows on ``device``: this thread's CPU time on the CPU, the wall clock
    after a synchronisation on a CUDA device (see the module docstring)."""
    if torch.device(device).type != "cuda":
        return time.thread_time

    def clock() -> float:
        torch.cuda.synchronize()
        return time.perf_counter()

    return clock


ROUNDS = 8  # chunks per row in ``alternated_rates``: the median of 8 is steady, the cost small


def alternated_rates(fns: dict[str, Callable[[], object]], seconds: float, device: str = "cpu",
                     rounds: int = ROUNDS, warmup: int = 3) -> dict[str, float]:
    """Calls per second of each of ``fns``, run in turn in ``rounds`` chunks of about
    ``seconds / rounds`` each (the chunk's call count set from one timed call after ``warmup``);
    per fn the median chunk's rate. The CPU's clock is this thread's CPU time; a CUDA device's
    the wall clock between synchronisations (see the module docstring)."""
    clock = device_clock(device)
    calls = {}
    for name, fn in fns.items():
        for _ in range(warmup):
            fn()
        t0 = clock()
        fn()
        calls[name] = max(1, math.ceil(seconds / rounds / max(clock() - t0, 1e-6)))
    chunks: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            t0 = clock()
            for _ in range(calls[name]):
                fn()
            chunks[name].append(calls[name] / max(clock() - t0, 1e-9))
    return {name: statistics.median(r) for name, r in chunks.items()}


def filled_buffer(cfg, n: int, generator: torch.Generator):
    """``make train``'s replay buffer holding ``n`` random transitions of the training keys."""
    from buv.replay import make_replay_buffer

    m, g = cfg.model, generator

    def r(*shape):
        return torch.randn(n, *shape, generator=g)

    flag = torch.zeros(n, 1, dtype=torch.bool)
    data = TensorDict({
        "observation": r(m.obs_dim), "action": r(m.action_dim).clamp(-1, 1),
        "supervised": torch.rand(n, 1, generator=g) < 0.5, "pid_action": r(m.action_dim).clamp(-1, 1),
        "next": {"observation": r(m.obs_dim), "reward": r(1), "done": flag, "terminated": flag,
                 "truncated": flag},
    }, batch_size=[n])
    rb = make_replay_buffer(cfg.replay, cfg.algo.batch_size, cfg.device, generator=g)
    rb.extend(data)
    return rb


def update_rows(cfg, seconds: float, fill: int) -> dict[str, float | None]:
    """``floor``, ``update`` and ``sample+update+prio`` rates for ``cfg``, measured in turn
    (``alternated_rates``); ``floor`` is None for an algorithm without one."""
    from buv.algorithms import Learner, get_algorithm
    from buv.bench.floor import FLOORS, random_batch
    from buv.envs import make_env

    fns: dict[str, Callable[[], object]] = {}
    if cfg.algo.name in FLOORS:
        torch.manual_seed(0)
        floor = FLOORS[cfg.algo.name](cfg.algo, cfg.target_update, cfg.model, cfg.device)
        floor_batch = random_batch(cfg.algo.batch_size, cfg.model, torch.Generator().manual_seed(0),
                                   cfg.device)
        fns["floor"] = lambda: floor.update(*floor_batch)
    torch.manual_seed(0)
    spec = make_env(1, cfg=cfg.env).action_spec
    entry = get_algorithm(cfg.algo.name)
    actor = entry.make_actor(cfg.model, spec, cfg.device)
    critic = entry.make_critic(cfg.model, cfg.device)
    learner = Learner(cfg.algo, cfg.target_update, actor, critic, spec,
                      aux_weight=cfg.supervision.aux_weight, total_updates=cfg.total_updates)
    rb = filled_buffer(cfg, fill, torch.Generator().manual_seed(0))
    batch = rb.sample()

    def full():
        sample = rb.sample()
        learner.update(sample)
        rb.update_tensordict_priority(sample)

    fns["update"] = lambda: learner.update(batch)
    fns["sample+update+prio"] = full
    return {"floor": None, **alternated_rates(fns, seconds, cfg.device)}


def loop_rates(cfg_overrides: list[str], algo: str, frames: int) -> dict[str, float]:
    """``buv.train.train`` for ``frames`` frames after its warm-up: updates/s and frames/s on
    ``device_clock`` (on the CPU this thread's CPU time: the loop runs in this thread, a
    synchronous collector, one torch thread, no logger). Two runs of the same seed, one to the
    first batch of updates after the warm-up and one ``frames`` further, each timed whole: the
    rates are of the difference, so the set-up, the warm-up and that first batch (the same work
    in both) drop out."""
    from buv.train import train

    base = train_config(algo, cfg_overrides)
    first = base.first_update_frames  # the batch that ends here runs the first updates
    clock = device_clock(base.device)
    cpu, updates, done = [], [], []
    for total in (first, first + frames):
        cfg = train_config(algo, [*cfg_overrides, f"total_frames={total}"])
        with tempfile.TemporaryDirectory(prefix="buv-bench-") as run_dir:
            t0 = clock()
            train(cfg, run_dir)
            cpu.append(clock() - t0)
            with (Path(run_dir) / "metrics.csv").open(newline="") as f:
                last = list(csv.DictReader(f))[-1]
        updates.append(float(last["perf/updates"]))
        done.append(float(last["frames"]))
    seconds = max(cpu[1] - cpu[0], 1e-9)
    return {"loop updates/s": (updates[1] - updates[0]) / seconds,
            "loop frames/s": (done[1] - done[0]) / seconds}


PAIRS = 3  # loop / SB3 pairs per row in ``loop_and_sb3``: a median of 3, at 3x one pair's time


def loop_and_sb3(cfg, overrides: list[str], frames: int, sb3_steps: int | None,
                 pairs: int = PAIRS) -> dict:
    """``loop_rates`` and SB3's updates/s (``buv.bench.sb3``, None without SB3 or the algorithm;
    on the CPU, this thread's CPU time) measured in turn, ``pairs`` times: the row's rates are the
    medians, ``x SB3`` the median of the pairs' ratios and ``x SB3 range`` their smallest and
    largest, so that a slow spell of the machine moves one pair, not the verdict."""
    from buv.bench.sb3 import sb3_class, sb3_model

    algo = cfg.algo.name
    model = None
    if sb3_steps is not None and sb3_class(algo) is not None:
        torch.set_num_threads(1)
        warm = min(200, sb3_steps)
        model = sb3_model(cfg, learning_starts=warm)
        model.learn(warm + 5)  # fills the warm-up and runs the first updates
    loop, sb3 = [], []
    for _ in range(pairs):
        loop.append(loop_rates(overrides, algo, frames))
        if model is not None:
            t0 = time.thread_time()
            model.learn(sb3_steps, reset_num_timesteps=False)
            sb3.append(sb3_steps / max(time.thread_time() - t0, 1e-9))
    row = {k: statistics.median(r[k] for r in loop) for k in loop[0]}
    ratios = [r["loop updates/s"] / s for r, s in zip(loop, sb3, strict=True)] if sb3 else []
    row.update({"SB3": statistics.median(sb3) if sb3 else None,
                "x SB3": statistics.median(ratios) if ratios else None,
                "x SB3 range": (min(ratios), max(ratios)) if ratios else None})
    return row


LOOP_OVERRIDES = ["logger=none", "logger.progress_bar=false", "eval.enabled=false",
                  "checkpoint.enabled=false"]


NO_LOOP = {"loop updates/s": None, "loop frames/s": None, "SB3": None, "x SB3": None,
           "x SB3 range": None}  # a row's loop and SB3 columns where they are not measured


def bench_train(algos: list[str], seconds: float, loop_frames: int, sb3_steps: int,
                fill: int = 20_000, sb3: bool = True, overrides: list[str] = (),
                pairs: int = PAIRS, loop: bool = True) -> list[dict]:
    """One row per algorithm, every figure measured in this process (see the module docstring);
    ``overrides`` (Hydra syntax) change ``make train``'s config for every row; ``loop=False``
    measures the update rows alone (the loop and SB3 columns ``n/a``)."""
    rows = []
    for algo in algos:
        cfg = train_config(algo, [*LOOP_OVERRIDES, *overrides])
        row: dict = {"algo": algo, "batch": cfg.algo.batch_size}
        row.update(update_rows(cfg, seconds, fill))
        row.update(loop_and_sb3(cfg, [*LOOP_OVERRIDES, *overrides], loop_frames,
                                sb3_steps if sb3 else None, pairs) if loop else NO_LOOP)
        rows.append(row)
    return rows


def _num(v, fmt="{:,.0f}") -> str:
    return "n/a" if v is None else fmt.format(v)


def format_train_rows(rows: list[dict]) -> str:
    lines = ["| algo | batch | floor upd/s | update upd/s | x floor | sample+update+prio upd/s "
             "| loop upd/s | loop frames/s | SB3 upd/s | x SB3 | x SB3 range |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        x_floor = None if r["floor"] is None else r["update"] / r["floor"]
        spread = r["x SB3 range"]
        spread = "n/a" if spread is None else f"{spread[0]:.2f}-{spread[1]:.2f}"
        lines.append(
            f"| {r['algo']} | {r['batch']} | {_num(r['floor'])} | {_num(r['update'])} | "
            f"{_num(x_floor, '{:.2f}')} | {_num(r['sample+update+prio'])} | "
            f"{_num(r['loop updates/s'])} | {_num(r['loop frames/s'])} | {_num(r['SB3'])} | "
            f"{_num(r['x SB3'], '{:.2f}')} | {spread} |")
    return "\n".join(lines)


__all__ = ["alternated_rates", "bench_train", "format_train_rows", "train_config"]
