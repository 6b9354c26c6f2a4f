"""Benchmarks that print figures; performance goals are checked here, never by timed tests.

    python -m buv.bench env     # env vehicle-steps/s: TorchRL batched vs the gymnasium loop
    python -m buv.bench gym-vector  # gymnasium SyncVectorEnv vs make_vec's batched plant
    python -m buv.bench train   # per algorithm: plain-torch floor, buv's update, loop, SB3
    python -m buv.bench solve   # frames and seconds to hold from all four starts: buv vs SB3
    python -m buv.bench scale   # env and train benches at a GPU's sizes (N, batch), one command

Every ratio is against a baseline measured in the same run (``docs/performance.md``).
"""

from __future__ import annotations

import argparse

import torch


def _positive(parser, name: str, values) -> None:
    bad = [v for v in (values if isinstance(values, list) else [values]) if v is not None and v <= 0]
    if bad:
        parser.error(f"{name} values must be > 0, got {bad}")


def _device(parser, value: str) -> str:
    """``value`` where torch and this machine have it, else the parser's error naming it."""
    from buv.config import DEVICES
    from buv.training.machine import check_device
    from buv.validation import ConfigError

    if not DEVICES.match(value):
        parser.error(f"--device {value!r} is not allowed: cpu, cuda, cuda:<i> or mps")
    try:
        check_device(value)
    except ConfigError as err:
        parser.error(f"--device: {err}")
    return value


def _machine(parser, algo: str, overrides: list[str]) -> None:
    """The parser's error, before anything is measured, where this machine cannot run make
    train's config for ``algo`` with ``overrides`` (its device, its replay: ``buv.train``'s own
    check; an override may name keys of that algorithm alone)."""
    from buv.bench.train import LOOP_OVERRIDES, train_config
    from buv.training.machine import check_machine
    from buv.validation import ConfigError

    try:
        check_machine(train_config(algo, [*LOOP_OVERRIDES, *overrides]))
    except ConfigError as err:
        parser.error(str(err))


def main(argv: list[str] | None = None) -> int:
    from buv.algorithms import ALGORITHMS
    from buv.bench.scale import BATCHES, COMPILE, LOOP_BATCH, LOOP_ENVS, SIZES
    from buv.bench.train import PAIRS

    parser = argparse.ArgumentParser(prog="python -m buv.bench", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("env", help="env throughput: TorchRL batched vs the gymnasium loop")
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096],
                   help="numbers of vehicles N to measure (eager)")
    p.add_argument("--compile", type=int, nargs="*", default=[4096], metavar="N",
                   help="N to measure with torch.compile'd physics (default 4096; none: --compile)")
    p.add_argument("--budget", type=int, default=1_000_000,
                   help="vehicle-steps per row (steps = budget / N, clamped to [50, 2000])")
    p.add_argument("--device", default="cpu",
                   help="torch device of the env and simulator rows (the gymnasium loop stays on "
                        "the CPU)")
    p = sub.add_parser("gym-vector", help="gymnasium vector envs: SyncVectorEnv vs the batched plant")
    p.add_argument("--num-envs", type=int, default=64, help="vehicles N (default 64)")
    p.add_argument("--steps", type=int, default=100, help="vector steps per row (default 100)")
    p = sub.add_parser("train", help="update and loop throughput per algorithm vs floor and SB3")
    p.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS),
                   help="algorithms of the registry to measure (default: all)")
    p.add_argument("--seconds", type=float, default=3.0,
                   help="[s] per row of floor, update and sample+update+prio, measured in turn "
                        "in 8 chunks (CPU time on the CPU)")
    p.add_argument("--loop-frames", type=int, default=12_288,
                   help="[frames] the training loop runs after its warm-up frames")
    p.add_argument("--sb3-steps", type=int, default=1_500,
                   help="SB3 env steps (= updates) timed after its warm-up")
    p.add_argument("--pairs", type=int, default=PAIRS,
                   help=f"loop / SB3 pairs measured in turn per algorithm; x SB3 is their median "
                        f"ratio (default {PAIRS})")
    p.add_argument("--no-sb3", action="store_true", help="skip Stable-Baselines3")
    p = sub.add_parser("solve", help="frames and seconds to the first all-starts hold, buv vs SB3")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--frames", type=int, default=180_000,
                   help="[frames] budget per run (make train's total_frames); unsolved = censored")
    p.add_argument("--sb3-frames", type=int, default=None,
                   help="[frames] budget per SB3 run (default --frames): SB3 collects one frame "
                        "per update, so its frames cost several times buv's seconds")
    p.add_argument("--eval-every", type=int, default=None,
                   help="[frames] evaluation interval for every method (default: eval.interval_frames)")
    p.add_argument("--sb3-algos", nargs="*", default=None, choices=list(ALGORITHMS),
                   help="SB3 algorithms to compare (default: every registry algorithm SB3 has; "
                        "none: --sb3-algos)")
    p = sub.add_parser("scale", help="env and train benches at a GPU's sizes, in one command")
    p.add_argument("--device", default="cuda", help="torch device of every buv row (default cuda)")
    p.add_argument("--sizes", type=int, nargs="+", default=SIZES, help="vehicles N of the env rows")
    p.add_argument("--compile", type=int, nargs="*", default=COMPILE, metavar="N",
                   help="N of the compiled env rows (none: --compile)")
    p.add_argument("--budget", type=int, default=1_000_000,
                   help="vehicle-steps per env row (steps = budget / N, clamped to [50, 2000])")
    p.add_argument("--batches", type=int, nargs="+", default=BATCHES,
                   help="replay batch sizes of the train rows")
    p.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS),
                   help="algorithms of the registry (default: all)")
    p.add_argument("--seconds", type=float, default=1.0,
                   help="[s] per update row (floor, update, sample+update+prio), in 8 chunks")
    p.add_argument("--loop-batch", type=int, default=LOOP_BATCH,
                   help="the batch size whose rows also time the training loop (not in "
                        "--batches: no loop)")
    p.add_argument("--loop-envs", type=int, default=LOOP_ENVS, help="vehicles of that loop")
    p.add_argument("--loop-frames", type=int, default=8192,
                   help="[frames] the loop runs after its warm-up frames")
    for name, p in sub.choices.items():
        p.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
        if name not in ("env", "gym-vector"):
            p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                           help="Hydra overrides of make train's config for every buv row "
                                "(e.g. num_envs=64 device=cuda)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s)", flush=True)
    if args.what == "env":
        from buv.bench.env import bench_env, format_rows

        bad = [v for v in [*args.sizes, *args.compile] if v < 1]
        if bad:
            parser.error(f"--sizes/--compile values must be >= 1, got {bad}")
        _positive(parser, "--budget", args.budget)
        device = _device(parser, args.device)
        print(f"budget {args.budget:,} vehicle-steps per row, device {device}", flush=True)
        print(format_rows(bench_env(args.sizes, args.budget, args.compile, device=device)))
    elif args.what == "gym-vector":
        from buv.bench.env import bench_gym_vector, format_rows

        if args.num_envs < 1 or args.steps < 1:
            parser.error(f"--num-envs and --steps must be >= 1, got {args.num_envs}, {args.steps}")
        print(format_rows(bench_gym_vector(args.num_envs, args.steps)).replace("x gym loop",
                                                                               "x SyncVectorEnv"))
    elif args.what == "train":
        from buv.bench.train import bench_train, format_train_rows

        _positive(parser, "--seconds/--loop-frames/--sb3-steps/--pairs",
                  [args.seconds, args.loop_frames, args.sb3_steps, args.pairs])
        _machine(parser, args.algos[0], args.set)
        print(format_train_rows(bench_train(args.algos, args.seconds, args.loop_frames,
                                            args.sb3_steps, sb3=not args.no_sb3,
                                            overrides=args.set, pairs=args.pairs)))
    elif args.what == "scale":
        from buv.bench.scale import bench_scale

        bad = [v for v in [*args.sizes, *args.compile, *args.batches, args.loop_batch,
                           args.loop_envs] if v < 1]
        if bad:
            parser.error("--sizes/--compile/--batches/--loop-batch/--loop-envs values must be "
                         f">= 1, got {bad}")
        _positive(parser, "--budget/--seconds/--loop-frames",
                  [args.budget, args.seconds, args.loop_frames])
        _machine(parser, args.algos[0], [f"device={args.device}", *args.set])  # device too
        bench_scale(args.device, args.sizes, args.compile, args.budget, args.batches, args.algos,
                    args.seconds, args.loop_batch, args.loop_envs, args.loop_frames, args.set)
    else:
        from buv.bench.solve import bench_solve, format_solve_rows

        _positive(parser, "--frames/--sb3-frames/--eval-every",
                  [args.frames, args.sb3_frames, args.eval_every])
        sb3_algos = args.sb3_algos
        if sb3_algos is None:
            from buv.bench.sb3 import sb3_class

            sb3_algos = [a for a in ALGORITHMS if sb3_class(a) is not None]
        print(format_solve_rows(bench_solve(args.seeds, args.frames, sb3_algos,
                                            eval_every=args.eval_every, overrides=args.set,
                                            sb3_frames=args.sb3_frames)))
    return 0


__all__ = ["main"]
