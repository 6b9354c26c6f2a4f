"""A run dir belongs to one training process at a time, and a resume belongs to its run.

``RunDirLock`` takes an exclusive ``flock`` on ``<run>/.lock`` for the life of the run (the
kernel drops it when the process dies, even by SIGKILL, so a stale lock never blocks a resume).
``check_resume_config`` refuses, before anything is written, a resume whose config contradicts
the run it continues, and a fresh run into a dir that already holds one. ``RunDirCallback`` (a
``hydra.callbacks`` entry of ``buv/conf/config.yaml``) runs before Hydra writes anything: it refuses
a run dir that cannot be written, and locks a sweep dir for the whole sweep, so that a second
sweep into it is refused before it touches the first one's ``multirun.yaml`` or runs.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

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

    def __init__(self, run_dir: str | os.PathLike, name: str = ".lock", what: str = "run dir",
                 holder: str = "training process", key: str = "hydra.run.dir",
                 why: str = "two runs in one dir would mix their metrics and checkpoints"):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / name
        self.what, self.holder, self.key, self.why = what, holder, key, why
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
                    f"{self.what} {self.run_dir} is in use by another {self.holder} (pid "
                    f"{holder}): {self.why}. Wait for it to finish, or give this "
                    f"{self.key.split('.')[1]} its own {self.key}") from None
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


def check_fresh_run_dir(run_dir: str | os.PathLike) -> bool:
    """A new run must not write into a dir that already holds a run it could continue (a
    ``checkpoints/last.pt``). A dir whose run stopped before its first checkpoint (a
    ``metrics.csv``, no ``last.pt``) holds nothing to resume: it is reused, and ``True`` says so
    (the caller starts its ``metrics.csv`` afresh)."""
    run_dir = Path(run_dir)
    if (run_dir / "checkpoints" / "last.pt").exists():
        raise ConfigError(f"hydra.run.dir={str(run_dir)!r} is not allowed: hydra.run.dir must "
                          f"be a dir without a run in it (it holds checkpoints/last.pt); continue "
                          f"that run with {shlex.quote(f'resume={quote_path(run_dir)}')}, or "
                          "choose another dir")
    return (run_dir / "metrics.csv").exists()


def command(*overrides: str) -> str:
    """The shell command that runs ``python -m buv.train`` with ``overrides`` (quoted for sh)."""
    return shlex.join(["python", "-m", "buv.train", *overrides])


def quote_path(path: str | os.PathLike) -> str:
    """``path`` as a Hydra override value: quoted when Hydra's grammar would split or read it
    (spaces, brackets, commas), so ``resume=<this>`` reaches the config as ``path``. (A path with
    both kinds of quote, a backslash or ``${`` cannot be passed through Hydra at all.)"""
    s = str(path)
    if s.startswith("/") and all(c.isalnum() or c in "/._-~+@%:" for c in s):
        return s  # unquoted only where Hydra cannot read a number, a bool or null
    return f"'{s}'" if "'" not in s else f'"{s}"'


def _refuse(message: str) -> None:
    """Print ``message`` and exit 2: a Hydra callback's way to stop a run before Hydra writes
    anything (``SystemExit`` passes Hydra's exception handling untouched)."""
    print(f"error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(2)


def _check_writable(key: str, path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".buv-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        _refuse(f"{key}={str(path)!r} is not allowed: {key} must be a dir this user can create "
                f"and write ({err.strerror or err}); choose another {key}")


class RunDirCallback(Callback):
    """Hydra callback (``buv/conf/config.yaml``, ``hydra.callbacks``): before a run, its run dir is
    writable; before a sweep, its sweep dir is writable, not in use by another sweep, and holds
    no earlier sweep's runs (a run with ``checkpoints/last.pt``). The sweep dir stays locked
    until the sweep ends (or its process dies)."""

    def __init__(self):
        self._sweep_lock: RunDirLock | None = None

    def on_run_start(self, config, **kwargs) -> None:
        _check_writable("hydra.run.dir", Path(str(config.hydra.run.dir)))

    def on_multirun_start(self, config, **kwargs) -> None:
        sweep = Path(str(config.hydra.sweep.dir))
        _check_writable("hydra.sweep.dir", sweep)
        lock = RunDirLock(sweep, ".sweep.lock", "sweep dir", "sweep", "hydra.sweep.dir",
                          "two sweeps in one dir would overwrite each other's multirun.yaml and "
                          "runs")
        try:
            lock.__enter__()
        except RunDirBusy as err:
            _refuse(str(err))
        runs = sorted(p.parent.parent.relative_to(sweep).as_posix()
                      for p in sweep.glob("**/checkpoints/last.pt"))
        if runs:
            lock.__exit__()
            _refuse(f"hydra.sweep.dir={str(sweep)!r} is not allowed: it holds an earlier "
                    f"sweep's runs ({', '.join(runs[:5])}{', ...' if len(runs) > 5 else ''}); "
                    f"continue one with {shlex.quote(f'resume={quote_path(sweep / runs[0])}')}, "
                    "or choose another "
                    "hydra.sweep.dir")
        self._sweep_lock = lock

    def on_multirun_end(self, config, **kwargs) -> None:
        if self._sweep_lock is not None:
            self._sweep_lock.__exit__()
            self._sweep_lock = None


def collected_frames(total_frames: int, frames_per_batch: int) -> int:
    """What a run of ``total_frames`` collects: whole batches (180000 frames of 256 are 180224)."""
    return -(-total_frames // frames_per_batch) * frames_per_batch


def check_resume_config(checkpoint: dict, cfg, config: dict, defaults: dict | None = None) -> None:
    """``config`` (the resume's resolved config, ``to_container(cfg)``) agrees with the one the
    checkpoint was written under, except for ``RESUME_MAY_CHANGE``; and the budget is larger than
    what is done. ``defaults`` (the schema's, ``buv.config.schema_defaults``) gives a key that
    the checkpoint's config lacks (an option added since the run started) its value for the run:
    the default, the behaviour there was before the option."""
    where = checkpoint.get("path", "the checkpoint")
    saved = checkpoint.get("config")
    if saved is None:  # written before checkpoints carried their config: only the algorithm
        saved, config = {"algo": {"name": checkpoint.get("algo")}}, {"algo": {"name": cfg.algo.name}}
        defaults = None
    old, new = _flat(saved), _flat(config)
    added = {k: v for k, v in _flat(defaults or {}).items() if k not in old and k in new}
    old.update(added)
    bad = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)
           and not any(k == p or (p.endswith(".") and k.startswith(p)) for p in RESUME_MAY_CHANGE)]
    if bad:
        diffs = "; ".join(f"{k}={new.get(k)!r} (the run has "
                          f"{old.get(k)!r}{', the default of an option added since' if k in added else ''})"
                          for k in bad)
        raise ConfigError(
            f"resume={cfg.resume!r} is not allowed with these overrides: they contradict the run "
            f"in {where}: {diffs}. A resumed run keeps its config except "
            f"{', '.join(p.rstrip('.') + ('.*' if p.endswith('.') else '') for p in RESUME_MAY_CHANGE)}; "
            "start a new run to change the rest")
    done = int(checkpoint["counters"].get("frames", 0))
    # A run's own total_frames reaches what it collected (whole batches): a finished run (killed
    # after its last save) resumes to a no-op.
    fpb = cfg.collector.frames_per_batch
    if collected_frames(cfg.total_frames, fpb) < done:
        raise ConfigError(f"total_frames={cfg.total_frames} is not allowed: total_frames must be "
                          f"> {done - fpb} when resuming {where}, which has already collected "
                          f"{done} frames (whole batches of collector.frames_per_batch={fpb})")
