"""Checkpoints: ``last.pt`` / ``best.pt`` written atomically, and an exact resume from them.

A training checkpoint holds everything the loop needs to continue as if it had never stopped:
the learner (nets, targets, optimizers, counters), the exploration/supervision schedules, the
replay buffer (contents, priorities, writer cursor, sampler generator), the envs' in-flight
state (every tensor and generator of the base env, its simulator and the transforms, and the
collector's carried tensordict: observations, PID state, episode returns), the warm-up
generator, the metrics accumulated since the last log row, the loop's counters, the resolved
config and the global RNGs (torch, numpy). Resumed at a checkpoint, a run on CPU continues with
the very numbers it would have produced uninterrupted.

A checkpoint is untrusted input: it is loaded with ``weights_only=True``, and a missing, empty,
truncated or foreign file raises ``CheckpointError`` naming it.
"""

from __future__ import annotations

import copy
import os
import shutil
import tempfile
from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data.replay_buffers.samplers import PrioritizedSampler

try:
    import resource
except ImportError:  # not POSIX: no file-size limit to report
    resource = None

FORMAT = "buv-train-checkpoint"
VERSION = 2  # 2: exact resume (replay priorities, env in-flight state, metric window)
READABLE = (1, 2)  # versions whose actor and counters load; only VERSION resumes
LAST, BEST, NONFINITE = "last.pt", "best.pt", "nonfinite.pt"


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, not one of ours or not for this run."""


class CheckpointWriteError(OSError):
    """A checkpoint could not be written (the earlier file of that name is intact)."""


def _write_limits(folder: Path) -> str:
    """The free space under ``folder`` and the process's file-size limit, for a failed write."""
    free = shutil.disk_usage(folder).free
    out = f"{free / 2**30:.1f} GiB free on its disk"
    if resource is not None:
        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY:
            out += f", a file-size limit (ulimit -f) of {soft / 2**10:.0f} KiB"
    return out


def _remove_orphans(path: Path) -> None:
    """Temp files of an earlier save of ``path`` that a kill left behind (the caller holds the
    run-dir lock, so no other writer owns them)."""
    for tmp in path.parent.glob(f"{path.name}.*.tmp"):
        tmp.unlink(missing_ok=True)


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically: a temp file in the same folder, fsync, then
    ``os.replace`` (a reader, or a crash mid-write, never sees a half-written file); temp files
    orphaned by an earlier kill are removed first."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save({"format": FORMAT, "version": VERSION, **state}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except (OSError, RuntimeError) as err:  # torch's zip writer reports a failed write as a RuntimeError
        Path(tmp).unlink(missing_ok=True)
        first = (str(err).strip().splitlines() or [""])[0][:200]
        raise CheckpointWriteError(f"could not write checkpoint {path} ({type(err).__name__}: "
                                   f"{first}; {_write_limits(path.parent)})") from err
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def resolve_checkpoint(path: str | os.PathLike, name: str = LAST) -> Path:
    """A run dir (``<run>/checkpoints/<name>``), a checkpoints dir or a ``.pt`` file -> the file."""
    p = Path(path).expanduser()
    if p.is_dir():
        for cand in (p / "checkpoints" / name, p / name):
            if cand.is_file():
                return cand
        raise CheckpointError(f"resume={str(path)!r}: no checkpoint found: expected "
                              f"{p / 'checkpoints' / name} (is this a buv run dir?)")
    if not p.is_file():
        raise CheckpointError(f"resume={str(path)!r}: no such run dir or checkpoint file")
    return p


def run_dir_of(checkpoint: str | os.PathLike) -> Path:
    """The run dir a checkpoint file belongs to (``<run>/checkpoints/last.pt`` -> ``<run>``)."""
    p = Path(checkpoint).expanduser().resolve()
    if p.is_dir():
        return p.parent if p.name == "checkpoints" else p
    return p.parent.parent if p.parent.name == "checkpoints" else p.parent


def load_checkpoint(path: str | os.PathLike, map_location="cpu") -> dict[str, Any]:
    """Load and check a checkpoint (``weights_only=True``); fails with ``CheckpointError`` naming
    the file if it is missing, empty, truncated, corrupt or not a buv training checkpoint."""
    p = resolve_checkpoint(path)
    if p.stat().st_size == 0:
        raise CheckpointError(f"checkpoint {p} is empty (0 bytes): it was never completely "
                              "written; resume from another checkpoint (e.g. best.pt) or start over")
    try:
        state = torch.load(p, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises several types for truncated/garbage/unsafe files
        first = (str(err).strip().splitlines() or [""])[0][:200]
        raise CheckpointError(f"checkpoint {p} is corrupt or unreadable "
                              f"({type(err).__name__}{': ' + first if first else ''})") from err
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {p} is not a buv training checkpoint "
                              f"(expected format={FORMAT!r})")
    if state.get("version") not in READABLE:
        raise CheckpointError(f"checkpoint {p} has version {state.get('version')!r}; this code "
                              f"reads versions {READABLE}")
    missing = [k for k in ("learner", "schedules", "counters", "rng") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {p} lacks {missing}")
    state["path"] = str(p)
    return state


# --- env in-flight state ------------------------------------------------------------------------
def _is_ours(obj) -> bool:
    return type(obj).__module__.startswith("buv.") and not isinstance(obj, torch.nn.Module)


def _scan(prefix: str, obj, depth: int = 0) -> Iterator[tuple[str, Any]]:
    """(path, tensor or generator) for every tensor/generator attribute of ``obj`` and of the
    plain buv objects it holds (the simulator, the target motion, event clocks)."""
    for k, v in sorted(vars(obj).items()):
        if isinstance(v, (torch.Tensor, torch.Generator)):
            yield f"{prefix}.{k}", v
        elif depth < 3 and _is_ours(v):
            yield from _scan(f"{prefix}.{k}", v, depth + 1)


def _holders(env) -> Iterator[tuple[str, Any]]:
    yield "base", getattr(env, "base_env", env)
    transform = getattr(env, "transform", None)
    for i, t in enumerate(transform if transform is not None else ()):
        yield f"transform{i}", t


def env_state(env) -> dict[str, torch.Tensor]:
    """Every tensor (cloned) and generator state the env and its transforms hold, by path."""
    out = {}
    for name, holder in _holders(env):
        for path, v in _scan(name, holder):
            out[path] = v.get_state() if isinstance(v, torch.Generator) else v.detach().clone()
    return out


def load_env_state(env, state: dict[str, torch.Tensor]) -> None:
    """Put ``env_state``'s tensors and generator states back (same config -> same paths)."""
    holders = dict(_holders(env))
    for path, value in state.items():
        head, *attrs = path.split(".")
        obj = holders[head]
        for a in attrs[:-1]:
            obj = getattr(obj, a)
        cur = getattr(obj, attrs[-1], None)
        if isinstance(cur, torch.Generator):
            cur.set_state(value)
        else:
            setattr(obj, attrs[-1], value.to(cur.device) if isinstance(cur, torch.Tensor) else value)


# --- replay buffer --------------------------------------------------------------------------------
def replay_state(rb) -> dict[str, Any]:
    """Contents, writer cursor, sampler generator and, for PER, each transition's priority.

    Of the storage only the ``len(rb)`` rows written so far: the rest of TorchRL's lazily
    allocated storage is uninitialised memory, which made the bytes of two identical runs'
    checkpoints differ (and an early checkpoint as large as a full buffer's)."""
    n = len(rb)
    out: dict[str, Any] = {"len": n, "writer": dict(rb._writer.state_dict()),
                           "rng": rb._rng.get_state() if rb._rng is not None else None}
    if n:
        storage = rb.storage.state_dict()
        storage["_storage"] = _map_rows(storage["_storage"], lambda v: v[:n].clone())
        out["storage"] = storage
    sampler = rb._sampler
    if isinstance(sampler, PrioritizedSampler) and n:
        idx = torch.arange(n)
        out["priority"] = {"sum": torch.as_tensor(sampler._sum_tree[idx]).clone(),
                           "min": torch.as_tensor(sampler._min_tree[idx]).clone(),
                           "max": tuple(sampler._max_priority)}
    return out


def _map_rows(tensors: OrderedDict, fn) -> OrderedDict:
    """``fn`` of each tensor of a TensorDict's state dict, keeping its ``_metadata`` (the batch
    sizes, carried as ``nn.Module`` state dicts carry theirs)."""
    out = OrderedDict((k, fn(v)) for k, v in tensors.items())
    out._metadata = copy.copy(getattr(tensors, "_metadata", OrderedDict()))
    return out


def load_replay_state(rb, state: dict[str, Any]) -> None:
    if state["len"]:
        storage = dict(state["storage"])
        size = rb.storage.max_size  # the rows never written come back as zeros (never sampled)
        storage["_storage"] = _map_rows(storage["_storage"], lambda v: torch.cat(
            [v, v.new_zeros(size - v.shape[0], *v.shape[1:])]))
        rb.storage.load_state_dict(storage)
    rb._writer.load_state_dict(state["writer"])
    if state["rng"] is not None:
        rb._rng.set_state(state["rng"])
    pr = state.get("priority")
    if pr is not None:
        sampler, idx = rb._sampler, torch.arange(state["len"])
        sampler._sum_tree[idx] = pr["sum"]
        sampler._min_tree[idx] = pr["min"]
        sampler._max_priority = tuple(pr["max"])


# --- global RNGs ----------------------------------------------------------------------------------
def global_rng_state() -> dict[str, Any]:
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    out = {"torch": torch.get_rng_state(),
           "numpy": {"keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos),
                     "has_gauss": int(has_gauss), "cached": float(cached)}}
    if torch.cuda.is_available():
        out["cuda"] = torch.cuda.get_rng_state_all()
    return out


def set_global_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available() and len(state["cuda"]) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(state["cuda"])
    if "numpy" in state:
        s = state["numpy"]
        np.random.set_state(("MT19937", s["keys"].numpy().astype(np.uint32), s["pos"],
                             s["has_gauss"], s["cached"]))


# --- the loop's state ------------------------------------------------------------------------------
def save_training_state(path: str | os.PathLike, *, actor, learner, schedules, counters: dict,
                        resume: dict | None = None, **extra) -> Path:
    """A checkpoint: the actor (``state["actor"]``, loadable into ``buv.models.make_actor``),
    the learner, schedules, counters and global RNGs; ``resume`` (from ``resume_state``) adds
    what an exact continuation needs."""
    state = {"actor": actor.state_dict(), "learner": learner.state_dict(),
             "schedules": schedules.state_dict(), "counters": dict(counters),
             "rng": global_rng_state(), **(resume or {}), **extra}
    return save_checkpoint(path, state)


def resume_state(*, rb, env, collector, window, warmup) -> dict[str, Any]:
    """What, beyond the learner and schedules, a run needs to continue exactly."""
    return {"replay": replay_state(rb), "env": env_state(env),
            "carrier": collector._carrier.to_dict(), "window": window.state_dict(),
            "warmup": warmup.generator.get_state() if warmup.generator is not None else None}


def restore_training_state(state: dict, *, learner, schedules, rb, env, collector, window,
                           warmup) -> dict:
    """Load a checkpoint's state (``load_checkpoint``'s result) into the live objects; returns
    the loop's counters. Call it last, after everything is built: building draws random numbers."""
    where = state.get("path", "the checkpoint")
    if state.get("version") != VERSION or "env" not in state:
        raise CheckpointError(f"resume: {where} was written by an older buv (version "
                              f"{state.get('version')}); it cannot be resumed exactly")
    try:
        learner.load_state_dict(state["learner"])
        schedules.load_state_dict(state["schedules"])
        load_replay_state(rb, state["replay"])
        load_env_state(env, state["env"])
        carrier = TensorDict.from_dict(state["carrier"], batch_size=env.batch_size,
                                       device=env.device)
        collector._carrier.update(carrier, inplace=True)
        window.load_state_dict(state["window"])
        if state["warmup"] is not None:
            warmup.generator.set_state(state["warmup"])
    except (KeyError, RuntimeError, ValueError, AttributeError, TypeError) as err:
        raise CheckpointError(f"resume: {where} does not fit this config "
                              f"({type(err).__name__}: {str(err).splitlines()[0][:200]})") from err
    set_global_rng_state(state["rng"])
    return dict(state["counters"])
