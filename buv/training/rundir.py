"""A run dir belongs to one training process at a time, and a resume belongs to its run.

``RunDirLock`` takes an exclusive ``flock`` on ``<run>/.lock`` for the life of the run (the
kernel drops it when the process dies, even by SIGKILL, so a stale lock never blocks a resume).
``check_resume_config`` refuses, before anything is written, a resume whose config contradicts
the run it continues, and a fresh run into a dir that already holds one.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from buv.validation import ConfigError

try:
    import fcntl
except ImportError:  # not POSIX: no lock
    fcntl = None

# What a resumed run may change: its budget and where its numbers go. Anything else would make
# the continuation a different experiment than the one its first part ran.
RESUME_MAY_CHANGE = ("total_frames", "resume", "num_threads", "device", "logger.",
                     "checkpoint.", "eval.interval_frames", "eval.pid_baseline")


class RunDirBusy(RuntimeError):
    """Another training process holds the run dir."""


class RunDirLock:
    """``with RunDirLock(run_dir): ...``: fail at once if another process holds ``run_dir``."""

    def __init__(self, run_dir: str | os.PathLike):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> RunDirLock:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise RunDirBusy(
                    f"run dir {self.run_dir} is in use by another training process (pid "
                    f"{holder}): two runs in one dir would mix their metrics and checkpoints. "
                    "Wait for it to finish, or give this run its own hydra.run.dir") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            self.path.unlink(missing_ok=True)
            os.close(self._fd)  # closing releases the flock
            self._fd = None


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}."))
    return {k.rstrip("."): v for k, v in out.items()}


def check_fresh_run_dir(run_dir: str | os.PathLike) -> None:
    """A new run must not write into a dir that already holds a run."""
    run_dir = Path(run_dir)
    found = [p.name for p in (run_dir / "checkpoints" / "last.pt", run_dir / "metrics.csv")
             if p.exists()]
    if found:
        raise ConfigError(f"hydra.run.dir={str(run_dir)!r} is not allowed: hydra.run.dir must "
                          f"be a dir without a run in it (it holds {', '.join(found)}); continue "
                          f"that run with resume={run_dir}, or choose another dir")


def check_resume_config(checkpoint: dict, cfg, config: dict) -> None:
    """``config`` (the resume's resolved config, ``to_container(cfg)``) agrees with the one the
    checkpoint was written under, except for ``RESUME_MAY_CHANGE``; and the budget is larger than
    what is done."""
    where = checkpoint.get("path", "the checkpoint")
    saved = checkpoint.get("config")
    if saved is None:  # written before checkpoints carried their config: only the algorithm
        saved, config = {"algo": {"name": checkpoint.get("algo")}}, {"algo": {"name": cfg.algo.name}}
    old, new = _flat(saved), _flat(config)
    bad = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)
           and not any(k == p or (p.endswith(".") and k.startswith(p)) for p in RESUME_MAY_CHANGE)]
    if bad:
        diffs = "; ".join(f"{k}={new.get(k)!r} (the run has {old.get(k)!r})" for k in bad)
        raise ConfigError(
            f"resume={cfg.resume!r} is not allowed with these overrides: they contradict the run "
            f"in {where}: {diffs}. A resumed run keeps its config except "
            f"{', '.join(p.rstrip('.') + ('.*' if p.endswith('.') else '') for p in RESUME_MAY_CHANGE)}; "
            "start a new run to change the rest")
    done = int(checkpoint["counters"].get("frames", 0))
    if cfg.total_frames < done:  # equal: a finished run (killed after its last save) is a no-op
        raise ConfigError(f"total_frames={cfg.total_frames} is not allowed: total_frames must be "
                          f">= {done} when resuming {where}, which has already collected {done} "
                          "frames")
