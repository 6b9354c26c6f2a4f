"""``python -m buv.bench env``: vehicle-steps per second through TorchRL (``env.rollout`` of
``buv.make_env`` with the MDP transforms and random actions) for several batch sizes, against the
gymnasium single-vehicle loop measured in the same run. At the largest N the unfused env
(``make_env(fused=False)``: each transform through TorchRL's calls) is measured in turns with the
fused default. ``--compile`` adds rows with ``sim.compile`` (the physics step and the observation
with the fused transforms under ``torch.compile``; warm-up = the first 3-step rollout, compilation
included), and a row of the collector's step loop without ``rollout``'s stacking; the last rows
time the bare simulator (no TorchRL) at the largest N, to show where time goes. ``--device``
puts the env and the simulator rows on another device (the gymnasium loop, the baseline, stays on
the CPU); on a CUDA device each timing starts and ends on a synchronisation, so it holds the
kernels' time.

``python -m buv.bench gym-vector``: what a gymnasium client gets at N vehicles, gymnasium's
``SyncVectorEnv`` of N single-vehicle envs against ``make_vec``'s vector entry point (the batched
plant), measured in the same run.
"""

from __future__ import annotations

import time

import torch


def _clock(device) -> float:
    """The wall clock, once ``device``'s queued kernels are done (a no-op on the CPU)."""
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)
    return time.perf_counter()


def _make(n: int, compile_sim: bool, fused: bool, device="cpu"):
    import buv

    env = buv.make_env(n, seed=0, sim={"compile": compile_sim}, fused=fused, device=device)
    t0 = _clock(device)
    env.rollout(3, break_when_any_done=False)  # warm-up (and compilation, if any)
    return env, _clock(device) - t0


def _rollout_time(env, steps: int) -> float:
    t0 = _clock(env.device)
    env.rollout(steps, break_when_any_done=False)
    return _clock(env.device) - t0


def _loop_time(env, steps: int) -> float:
    """The collector's use of the env without ``rollout``'s stacking of the steps: random action,
    ``step_and_maybe_reset``."""
    td = env.reset()
    t0 = _clock(env.device)
    for _ in range(steps):
        td = env.rand_action(td)
        _, td = env.step_and_maybe_reset(td)
    return _clock(env.device) - t0


def _torchrl_rates(n: int, steps: int, compile_sim: bool, variants: list[tuple[str, bool, bool]],
                   rounds: int = 3, device="cpu") -> list[dict]:
    """Rows for ``variants`` (label, fused, rollout or step loop) at ``n``, measured in turns
    (``rounds`` times each, best kept) so that a change in the machine's load hits them alike."""
    envs = {}
    for _label, fused, _ in variants:
        if fused not in envs:
            envs[fused] = _make(n, compile_sim, fused, device)
    best = {label: float("inf") for label, _, _ in variants}
    for _ in range(rounds):
        for label, fused, rollout in variants:
            env = envs[fused][0]
            best[label] = min(best[label], (_rollout_time if rollout else _loop_time)(env, steps))
    return [{"backend": label, "N": n, "steps": steps, "rate": n * steps / best[label],
             "warm": envs[fused][1]} for label, fused, _ in variants]


def _sim_rate(n: int, steps: int, compile_sim: bool, device="cpu") -> tuple[float, float]:
    """The simulator alone (no TorchRL): where the env's time goes that is not physics."""
    from buv.envs.task import TaskConfig
    from buv.sim import BUVSimulator, SimConfig

    sim = BUVSimulator(SimConfig(compile=compile_sim), TaskConfig().target, n, device=device)
    cmd = (torch.rand(n, 2) * 2 - 1).to(device)
    t0 = _clock(device)
    sim.step(cmd)
    warm = _clock(device) - t0
    t0 = _clock(device)
    for _ in range(steps):
        sim.step(cmd)
    return n * steps / (_clock(device) - t0), warm


def _gym_rate(steps: int) -> float:
    import gymnasium as gym

    import buv  # noqa: F401  (registers buv/Tracking-v0)

    env = gym.make("buv/Tracking-v0")
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(5):
        env.step(env.action_space.sample())
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_env(sizes: list[int], budget: int, compile_sizes: list[int],
              device="cpu") -> list[dict]:
    """Measure every row in this one process; ratios are against the gymnasium loop of this run.
    ``fused`` rows are ``buv.make_env`` as it comes (its MDP transforms in one pass, a compiled
    graph with ``sim.compile``); ``unfused`` rows are ``make_env(fused=False)``, each transform
    through TorchRL's calls, measured in turns with them at the largest N. The env and simulator
    rows run on ``device``, the gymnasium loop on the CPU."""
    gym_steps = max(100, budget // 4096)
    rows = [{"backend": "gymnasium loop", "N": 1, "steps": gym_steps, "rate": _gym_rate(gym_steps),
             "warm": 0.0}]
    largest = max(sizes) if sizes else None
    for n in sizes:
        steps = max(50, min(2000, budget // n))
        variants = [("torchrl fused eager", True, True)]
        if n == largest:
            variants.append(("torchrl unfused eager", False, True))
        rows += _torchrl_rates(n, steps, False, variants, device=device)
    for n in compile_sizes:
        steps = max(50, min(2000, budget // n))
        rows += _torchrl_rates(n, steps, True, [
            ("torchrl fused compiled", True, True), ("torchrl unfused compiled", False, True),
            ("torchrl fused compiled, step loop (no rollout stack)", True, False)], device=device)
    if sizes:
        n = largest
        steps = max(50, min(2000, budget // n))
        for compiled in ([False, True] if n in compile_sizes else [False]):
            rate, warm = _sim_rate(n, steps, compiled, device)
            label = "simulator only, " + ("compiled" if compiled else "eager")
            rows.append({"backend": label, "N": n, "steps": steps, "rate": rate, "warm": warm})
    return rows


def _gym_vector_rate(env, steps: int) -> float:
    env.reset(seed=0)
    env.action_space.seed(0)
    env.step(env.action_space.sample())
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(env.action_space.sample())  # both autoreset on the next step (NEXT_STEP)
    return env.num_envs * steps / (time.perf_counter() - t0)


def bench_gym_vector(n: int, steps: int) -> list[dict]:
    """Vehicle-steps/s of the two gymnasium vector envs at ``n`` vehicles, SyncVectorEnv first."""
    import gymnasium as gym

    import buv  # noqa: F401  (registers buv/Tracking-v0)

    rows = []
    for label, mode in (("gymnasium SyncVectorEnv", "sync"),
                        ("gymnasium make_vec vector_entry_point", "vector_entry_point")):
        env = gym.make_vec("buv/Tracking-v0", num_envs=n, vectorization_mode=mode)
        rows.append({"backend": label, "N": n, "steps": steps, "rate": _gym_vector_rate(env, steps),
                     "warm": 0.0})
        env.close()
    return rows


def format_rows(rows: list[dict]) -> str:
    base = rows[0]["rate"]
    lines = ["| backend | N | steps | vehicle-steps/s | x gym loop | warm-up s |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['backend']} | {r['N']} | {r['steps']} | {r['rate']:,.0f} | "
                     f"{r['rate'] / base:,.1f} | {r['warm']:.1f} |")
    return "\n".join(lines)


__all__ = ["bench_env", "bench_gym_vector", "format_rows"]
