"""Checkpoints: ``last.pt`` / ``best.pt`` written atomically, and resume from a run dir.

A checkpoint holds everything the loop needs to continue as if never stopped, except the replay
buffer and the envs' in-flight episodes: the learner (nets, targets, optimizers, counters), the
exploration/supervision schedules, the loop's counters, the best evaluation score so far and the
RNG states (torch's global generator and every generator inside the env). It is loaded with
``weights_only=True``: a checkpoint is untrusted input.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict

FORMAT = "buv-train-checkpoint"
VERSION = 1
LAST, BEST = "last.pt", "best.pt"


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable or not one of ours."""


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically: a temp file in the same folder, then ``os.replace``
    (a reader, or a crash mid-write, never sees a half-written file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save({"format": FORMAT, "version": VERSION, **state}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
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


def load_checkpoint(path: str | os.PathLike, map_location="cpu") -> dict[str, Any]:
    """Load and check a checkpoint (``weights_only=True``); fails with ``CheckpointError`` naming
    the file if it is missing, truncated, corrupt or not a buv training checkpoint."""
    p = resolve_checkpoint(path)
    try:
        state = torch.load(p, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises several types for truncated/garbage/unsafe files
        raise CheckpointError(f"checkpoint {p} is corrupt or unreadable "
                              f"({type(err).__name__}: {str(err).splitlines()[0][:200]})") from err
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {p} is not a buv training checkpoint "
                              f"(expected format={FORMAT!r})")
    if state.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {p} has version {state.get('version')!r}; this code "
                              f"reads version {VERSION}")
    missing = [k for k in ("learner", "schedules", "counters", "rng") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {p} lacks {missing}")
    return state


# --- RNG state -------------------------------------------------------------------------------------
def _generators(env) -> Iterator[tuple[str, torch.Generator]]:
    """Every ``torch.Generator`` the env owns: the base env's and those of its transforms (the
    disturbances' event clocks), named by position so that a rebuilt env maps onto them."""
    seen: set[int] = set()

    def scan(prefix: str, obj, depth: int = 0):
        if isinstance(obj, torch.Generator):
            if id(obj) not in seen:
                seen.add(id(obj))
                yield prefix, obj
            return
        if depth > 2 or not hasattr(obj, "__dict__"):
            return
        for k, v in sorted(vars(obj).items()):
            if isinstance(v, torch.Generator) or (hasattr(v, "generator") and not isinstance(v, torch.nn.Module)):
                yield from scan(f"{prefix}.{k}", v, depth + 1)

    base = getattr(env, "base_env", env)
    yield from scan("base", base)
    transform = getattr(env, "transform", None)
    if transform is not None:
        for i, t in enumerate(transform):
            yield from scan(f"transform{i}", t)


def rng_state(env=None) -> dict[str, torch.Tensor]:
    out = {"torch": torch.get_rng_state()}
    if env is not None:
        out.update({f"env.{k}": g.get_state() for k, g in _generators(env)})
    return out


def set_rng_state(state: dict[str, torch.Tensor], env=None) -> None:
    torch.set_rng_state(state["torch"])
    if env is not None:
        for k, g in _generators(env):
            if f"env.{k}" in state:
                g.set_state(state[f"env.{k}"])


# --- the loop's state ------------------------------------------------------------------------------
def save_training_state(path: str | os.PathLike, *, actor, learner, schedules, counters: dict,
                        env, rb=None, **extra) -> Path:
    """Everything to continue training (``rb`` given: its contents too) or to deploy the actor
    (``state["actor"]``, loadable into ``buv.models.make_actor``)."""
    state = {"actor": actor.state_dict(), "learner": learner.state_dict(),
             "schedules": schedules.state_dict(), "counters": dict(counters),
             "rng": rng_state(env), **extra}
    if rb is not None:
        n = len(rb)
        # clone: a slice is a view of the whole preallocated storage, which torch.save would write
        state["replay"] = rb.storage[:n].exclude("index").clone().to_dict() if n else {}
        state["replay_len"] = n
    return save_checkpoint(path, state)


def restore_training_state(path: str | os.PathLike, *, learner, schedules, rb, env) -> dict:
    """Load a checkpoint (a run dir means its ``checkpoints/last.pt``) into the learner,
    schedules, replay buffer and RNGs; returns the loop's counters. The replayed transitions
    re-enter with the maximum priority; the envs start fresh episodes."""
    state = load_checkpoint(path)
    try:
        learner.load_state_dict(state["learner"])
        schedules.load_state_dict(state["schedules"])
    except (KeyError, RuntimeError, ValueError) as err:
        raise CheckpointError(f"resume={str(path)!r}: the checkpoint does not fit this config "
                              f"({type(err).__name__}: {str(err).splitlines()[0][:200]})") from err
    if state.get("replay_len"):
        rb.extend(TensorDict.from_dict(state["replay"], batch_size=[state["replay_len"]]))
    set_rng_state(state["rng"], env)
    return dict(state["counters"])
