"""``python -m buv.bench scale``: the env and train benches at a GPU's sizes, in one command.

Issue 22's device check: on ``--device`` (default ``cuda``), the env bench (``buv.bench.env``) at
N = ``--sizes`` vehicles (default 4,096 to 65,536; ``--compile`` adds ``sim.compile`` rows at the
N it names), then the train bench (``buv.bench.train``) once per ``--batches`` size (default 128
to 4,096): the floor, the update and sample+update+prio rows of every algorithm at that batch,
and, at ``--loop-batch`` only, the training loop itself with ``--loop-envs`` vehicles (one
collector batch of ``--loop-envs`` frames per step, as many warm-up frames). Stable-Baselines3 is
not measured (it runs on the CPU). Each table is printed as soon as it is measured, so a run cut
off by a time limit still shows what it did. ``--device cpu`` with small sizes runs the same code
on a CPU (the test suite does).
"""

from __future__ import annotations

from buv.bench.env import bench_env, format_rows
from buv.bench.train import bench_train, format_train_rows

SIZES = [4096, 16_384, 65_536]  # vehicles N of the env rows
COMPILE = [65_536]  # N of the compiled env rows (each compiled env pays its compilation once)
BATCHES = [128, 1024, 4096]  # replay batch sizes of the train rows
LOOP_BATCH = 1024  # the batch size whose rows also time the training loop
LOOP_ENVS = 4096  # vehicles of that loop


def loop_overrides(num_envs: int) -> list[str]:
    """The loop's collector at ``num_envs`` vehicles: one vector step per batch, one batch of
    warm-up (the config needs frames_per_batch to be a multiple of num_envs)."""
    return [f"num_envs={num_envs}", f"collector.frames_per_batch={num_envs}",
            f"collector.init_frames={num_envs}"]


def bench_scale(device: str, sizes: list[int], compile_sizes: list[int], budget: int,
                batches: list[int], algos: list[str], seconds: float, loop_batch: int,
                loop_envs: int, loop_frames: int, overrides: list[str] = ()) -> None:
    """Print the env table, then one train table per batch size; ``overrides`` (Hydra syntax) go
    after the batch's own to every train row."""
    print(f"env on {device}: N = {sizes}, compiled at {compile_sizes}, {budget:,} vehicle-steps "
          "per row", flush=True)
    print(format_rows(bench_env(sizes, budget, compile_sizes, device=device)), flush=True)
    for batch in batches:
        loop = batch == loop_batch
        rows_overrides = [f"device={device}", f"algo.batch_size={batch}",
                          *loop_overrides(loop_envs), *overrides]
        print(f"\ntrain on {device}, batch {batch}"
              + (f", the loop at {loop_envs} vehicles, {loop_frames} frames" if loop else
                 ", update rows only"), flush=True)
        print(format_train_rows(bench_train(algos, seconds, loop_frames, sb3_steps=0, sb3=False,
                                            overrides=rows_overrides, pairs=1, loop=loop)),
              flush=True)


__all__ = ["BATCHES", "COMPILE", "LOOP_BATCH", "LOOP_ENVS", "SIZES", "bench_scale",
           "loop_overrides"]
