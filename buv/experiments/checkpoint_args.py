"""What a ``checkpoint=`` argument of ``python -m buv.eval`` (or a study) names: run dirs and
``.pt`` files, a sweep dir expanded to its runs. Imports no torch, so that a path that does not
exist is refused before the evaluation's imports."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from buv.validation import PolicyLoadError as CheckpointLoadError

__all__ = ["CheckpointLoadError", "expand_checkpoints"]


def _is_run_dir(p: Path) -> bool:
    return (p / "checkpoints").is_dir() or any(p.glob("*.pt"))


def expand_checkpoints(paths: str | Sequence[str] | None) -> list[Path]:
    """Checkpoint arguments -> paths: a run dir, a ``.pt`` file, or a sweep dir (expanded to its
    run dirs, in job order). A path that does not exist fails here, naming it."""
    if paths is None:
        return []
    if isinstance(paths, (str, Path)):
        paths = [paths]
    out: list[Path] = []
    for raw in paths:
        p = Path(str(raw)).expanduser()
        if not p.exists():
            raise CheckpointLoadError(f"checkpoint={str(raw)!r}: no such run dir or checkpoint file")
        if p.is_dir() and not _is_run_dir(p):
            runs = sorted((d for d in p.iterdir() if d.is_dir() and _is_run_dir(d)),
                          key=lambda d: (not d.name.isdigit(), int(d.name) if d.name.isdigit() else 0, d.name))
            if not runs:
                raise CheckpointLoadError(
                    f"checkpoint={str(raw)!r}: no checkpoint found: expected {p / 'checkpoints'}"
                    " (a run dir of python -m buv.train), a .pt file, or a sweep dir of run dirs")
            out.extend(runs)
        else:
            out.append(p)
    return out
