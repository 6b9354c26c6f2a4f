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

import csv
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# A few hundred frames: 4 vehicles, 30-step episodes, evaluation and checkpoints on.
TINY = ["num_envs=4", "total_frames=192", "collector.frames_per_batch=32", "collector.init_frames=64",
        "algo.batch_size=32", "collector.utd_ratio=0.125", "env.task.max_steps=30",
        "eval.interval_frames=96", "checkpoint.interval_frames=96", "logger.interval_frames=64",
        "logger.progress_bar=false", "replay.size=1000"]
# The sweep the evaluation, report, results and study tests share: seeds 0, 1 x supervision pid,
# none (jobs 0: s0 pid, 1: s0 none, 2: s1 pid, 3: s1 none), 512 frames each.
TINY_SWEEP_ARGS = [
    "-m", "hydra.launcher.n_jobs=1", "seed=0,1", "supervision=pid,none", "total_frames=512",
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


def run_train(*overrides: str, timeout: int = 180, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m buv.train <overrides>`` as a user runs it (not checked: see ``ok``)."""
    return subprocess.run([sys.executable, "-m", "buv.train", *overrides], cwd=cwd, env=cli_env(),
                          capture_output=True, text=True, timeout=timeout)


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
