"""Shared test setup: the thread count, the helpers every CLI test uses, and the fixture layer.

One intra-op thread: on a 2-core machine MKL's vectorised sin/cos/exp with 2 threads slow down by
~1000x under any CPU contention, and the batched simulator's tensors are too small to gain from
threads anyway.

The fixture layer: ``trained_run(*overrides)`` and ``tiny_sweep`` are tiny runs of the real
``python -m buv.train``, each built once per test session and shared by every test that asks for
the same overrides (under pytest-xdist, once for all workers: a file lock guards each build).
They are read-only: a test that changes a run's files copies it first (``copy_run``).
"""

from __future__ import annotations

import atexit
import csv
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from forkserver import ForkServer

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# A few hundred frames: 4 vehicles, 30-step episodes, evaluation and checkpoints on.
TINY = ["num_envs=4", "total_frames=192", "collector.frames_per_batch=32", "collector.init_frames=64",
        "algo.batch_size=32", "collector.utd_ratio=0.125", "env.task.max_steps=30",
        "eval.interval_frames=96", "checkpoint.interval_frames=96", "logger.interval_frames=64",
        "logger.progress_bar=false", "replay.size=1000"]
# The sweep the evaluation, report, results and study tests share: seeds 0, 1 x supervision pid,
# none (jobs 0: s0 pid, 1: s0 none, 2: s1 pid, 3: s1 none), 512 frames each. Hydra's basic
# launcher runs the jobs in the command's own process, one after another: no joblib worker to
# start and import torch again (the joblib launcher has its own test in test_train_e2e).
TINY_SWEEP_ARGS = [
    "-m", "hydra/launcher=basic", "seed=0,1", "supervision=pid,none", "total_frames=512",
    "num_envs=4", "collector.frames_per_batch=128", "collector.init_frames=128",
    "eval.interval_frames=128", "algo.batch_size=32", "logger=none", "logger.progress_bar=false",
    "checkpoint.interval_frames=256",
]


def cli_env(**extra: str) -> dict[str, str]:
    """The environment of a real-CLI subprocess: this checkout first on the path, one thread,
    wandb offline and quiet, Hydra's short errors (what a user sees)."""
    env = dict(os.environ)
    env.pop("SLURM_CPUS_PER_TASK", None)
    env.update(PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p),
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", WANDB_MODE="offline",
               WANDB_SILENT="true", HYDRA_FULL_ERROR="0")
    env.update(extra)
    return env


# --- the real command line, through the fork server (tests/forkserver.py) -----------------------
_FORK: dict[str, ForkServer] = {}


def _fork_server(env: dict[str, str]) -> ForkServer | None:
    """This test process's fork server, or None where ``env`` needs a fresh interpreter: another
    ``PYTHONPATH`` (a test that hides or replaces a library) or ``BUV_TEST_FORK=0``."""
    base = cli_env()
    if os.environ.get("BUV_TEST_FORK", "1") == "0" or env.get("PYTHONPATH") != base["PYTHONPATH"]:
        return None
    if "server" not in _FORK:
        tmp = tempfile.mkdtemp(prefix="buv-fork-")
        atexit.register(shutil.rmtree, tmp, ignore_errors=True)  # after close (atexit is LIFO): socket, log, dir
        _FORK["server"] = ForkServer(base, Path(tmp))
        atexit.register(_FORK["server"].close)
    return _FORK["server"]


def popen_m(module: str, *args: str, env: dict[str, str] | None = None, cwd: Path = ROOT,
            sigint_default: bool = False):
    """``python -m module *args`` started with piped text stdout/stderr: a ``subprocess.Popen``
    or, through the fork server, an object with the same ``pid``, ``poll``, ``wait``,
    ``communicate``, ``send_signal``, ``kill``, ``returncode``, ``stdout`` and ``stderr``.
    ``sigint_default``: SIGINT as a terminal leaves it, whatever this process inherited (a test
    run from a background job inherits SIGINT ignored, and a Ctrl-C test would then time out)."""
    env = cli_env() if env is None else env
    server = _fork_server(env)
    if server is not None:
        return server.popen(module, list(args), cwd=cwd, env=env,
                            sigint_ignored=False if sigint_default else None)
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interactive_signals if sigint_default else None)


def run_m(module: str, *args: str, env: dict[str, str] | None = None, cwd: Path = ROOT,
          timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m module *args`` to its end, output captured (``subprocess.run``'s result; not
    checked: see ``ok``); killed and ``subprocess.TimeoutExpired`` after ``timeout`` seconds."""
    proc = popen_m(module, *args, env=env, cwd=cwd)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    return subprocess.CompletedProcess([sys.executable, "-m", module, *args], proc.returncode,
                                       out, err)


def run_train(*overrides: str, timeout: int = 180, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m buv.train <overrides>`` as a user runs it (not checked: see ``ok``)."""
    return run_m("buv.train", *overrides, cwd=cwd, timeout=timeout)


def ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-6000:]
    return proc


def wall_clock(column: str) -> bool:
    return "time" in column or "fps" in column


def metrics_rows(run_dir: Path) -> list[dict[str, str]]:
    """A run's metrics.csv without its wall-clock columns (what a seed must reproduce)."""
    with (Path(run_dir) / "metrics.csv").open(newline="") as f:
        return [{k: v for k, v in r.items() if not wall_clock(k)} for r in csv.DictReader(f)]


def check_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.is_file(), path
    data = path.read_bytes()
    assert len(data) > 0 and data[:8] == PNG_SIGNATURE, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 50, (path, img.shape)


def copy_run(run: Path, to: Path) -> Path:
    """A private copy of a shared run (for a test that writes into it)."""
    shutil.copytree(run, to)
    return to


@pytest.fixture(scope="session")
def shared_dir(tmp_path_factory) -> Path:
    """Where the session's shared runs live: one directory for all xdist workers (each worker's
    base temp dir is a subdirectory of the session's)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def _build_once(path: Path, build) -> Path:
    """``build(path)`` unless a finished one is there; under a lock, so xdist workers share it."""
    from filelock import FileLock

    done = path.with_name(path.name + ".done")
    with FileLock(str(path) + ".lock"):
        if not done.is_file():
            shutil.rmtree(path, ignore_errors=True)
            build(path)
            done.write_text("ok")
    return path


@pytest.fixture(scope="session")
def trained_run(shared_dir):
    """``trained_run(*overrides)`` -> the run dir of ``python -m buv.train <overrides>``, trained
    once per session for each distinct list of overrides."""
    def get(*overrides: str) -> Path:
        key = hashlib.sha1("\0".join(overrides).encode()).hexdigest()[:12]

        def build(run: Path) -> None:
            ok(run_train(*overrides, f"hydra.run.dir={run}", timeout=600))

        return _build_once(shared_dir / f"run-{key}", build)

    return get


@pytest.fixture(scope="session")
def tiny_sweep(shared_dir) -> Path:
    """TINY_SWEEP_ARGS' 2 x 2 sweep made by the real ``python -m buv.train -m``."""
    def build(sweep: Path) -> None:
        ok(run_train(*TINY_SWEEP_ARGS, f"hydra.sweep.dir={sweep}", cwd=shared_dir, timeout=600))

    return _build_once(shared_dir / "tiny_sweep", build)


def tiny_run_overrides(algo: str, supervision: str, logger: str = "logger=csv") -> list[str]:
    """The overrides of the end-to-end tests' tiny runs (tests/test_train_e2e.py), which the
    load_policy and export tests reuse through ``trained_run``."""
    return [f"algo={algo}", f"supervision={supervision}", logger, *TINY]


# The tiny SAC run with a non-default actor that the end-to-end, load_policy and export tests
# share (SAC: a stochastic actor, the hardest to load back deterministic).
SAC_RUN = [*tiny_run_overrides("sac", "pid"), "model.actor_hidden=[32,16]"]


@pytest.fixture(scope="session")
def sac_run(trained_run) -> Path:
    return trained_run(*SAC_RUN)


# --- a training run driven as a process (the fault and user-input tests) -------------------------
def _interactive_signals() -> None:
    """In the child, SIGINT as a terminal leaves it: a test run from a background job (nohup,
    ``cmd &`` in a script) inherits SIGINT ignored, and Python then keeps ignoring it at start-up,
    so a Ctrl-C test would time out there and pass only from a terminal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_train(*overrides: str):
    return popen_m("buv.train", *overrides, sigint_default=True)


def logged_frames(run_dir: Path) -> int:
    try:
        with (run_dir / "metrics.csv").open(newline="") as f:
            return max((int(r["frames"]) for r in csv.DictReader(f) if r.get("frames")), default=0)
    except (OSError, ValueError, KeyError):
        return 0


def wait_for(cond, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.05)


# --- the config as the command line composes it --------------------------------------------------
def composed(*overrides: str):
    from hydra import compose, initialize_config_module

    from buv.config import load_config

    with initialize_config_module(config_module="buv.conf", version_base="1.3"):
        return load_config(compose(config_name="config", overrides=list(overrides)))


# --- a synthetic sweep as buv.train writes it (the report tests) ---------------------------------
FRAMES = list(range(1000, 10001, 1000))
# supervision -> per seed: (frames at which eval success first reaches >= 0.9 or None,
#                           final success, final cumulative reward, final control steps)
SYNTH = {
    True: [(3000, 1.0, 10.0, 30.0), (3000, 0.9, 12.0, 32.0), (4000, 1.0, 14.0, float("nan")),
           (9000, 0.95, 30.0, 40.0)],
    False: [(6000, 1.0, 5.0, 50.0), (8000, 0.9, 6.0, 52.0), (10000, 1.0, 7.0, 54.0),
            (None, 0.5, -3.0, float("nan"))],
}


def wall_rate(seed: int) -> float:
    return 0.01 + 0.001 * seed  # [s/frame]


def write_run(d: Path, seed: int, sup: bool, hit, final_success, final_reward, final_steps,
              overrides: bool = True) -> None:
    """A run dir as buv.train writes it: .hydra/{config,overrides}.yaml and a wide metrics.csv
    with a pid/* row at frame 0, eval/* rows at the eval frames and train/perf rows between."""
    (d / ".hydra").mkdir(parents=True)
    cfg = {"seed": seed, "total_frames": 10000, "algo": {"name": "ddpg", "gamma": 0.95},
           "supervision": {"enabled": sup, "pro0": 1.0 if sup else 0.0},
           "logger": {"backend": "none"}, "env": {"task": {"max_steps": 200}}}
    (d / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    if overrides:
        ov = [f"seed={seed}", f"supervision={'pid' if sup else 'none'}", "total_frames=10000"]
        (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(ov))
    cols = ["frames", "pid/success_rate", "pid/control_steps", "pid/cumulative_reward",
            "eval/success_rate", "eval/reach_rate", "eval/hold_fraction", "eval/control_steps",
            "eval/cumulative_reward", "train/episode_reward", "perf/wall_time", "perf/frames_per_s"]
    rows = [{"frames": 0, "pid/success_rate": 1, "pid/control_steps": 25.5,
             "pid/cumulative_reward": 159.26}]
    for f in FRAMES:
        rows.append({"frames": f - 500, "train/episode_reward": -1.0,
                     "perf/wall_time": (f - 500) * wall_rate(seed), "perf/frames_per_s": 100})
        reached = hit is not None and f >= hit
        last = f == FRAMES[-1]
        success = final_success if last else (max(final_success, 0.9) if reached else 0.5)
        rows.append({"frames": f, "eval/success_rate": success, "eval/reach_rate": 1.0,
                     "eval/hold_fraction": 0.8,
                     "eval/control_steps": final_steps if last else 40.0,
                     "eval/cumulative_reward": final_reward if last else 0.0})
        rows.append({"frames": f, "train/episode_reward": -1.0,
                     "perf/wall_time": f * wall_rate(seed), "perf/frames_per_s": 100})
    with (d / "metrics.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("nan" if isinstance(v, float) and np.isnan(v) else v) for k, v in r.items()})


def synthetic_sweep(root: Path, overrides: bool = True) -> Path:
    job = 0
    for seed in range(4):
        for sup in (True, False):
            write_run(root / str(job), seed, sup, *SYNTH[sup][seed], overrides=overrides)
            job += 1
    (root / "multirun.yaml").write_text("hydra: {}\n")
    return root
