"""The algorithm registry: every module of this package defines one ``ALGORITHM`` entry
(``buv.algorithms.base.Algorithm``) and is found here by name, so that a new algorithm is one
module here plus one YAML in ``buv/conf/algo/``.

``ALGORITHMS`` maps each name to its entry, in a stable order (``DEFAULT`` first, then
alphabetical).

A registry module imports its TorchRL loss inside its ``build_loss``: ``buv.config`` reads the
entries (their names and config dataclasses) to build the schema, and Hydra's composition, its
errors and its tab completion run without torch.
"""

from __future__ import annotations

import importlib
import pkgutil

from buv.algorithms.base import Algorithm
from buv.validation import choice

DEFAULT = "ddpg"  # the paper's algorithm (Algorithm 1): the default of every config


def _discover() -> dict[str, Algorithm]:
    found: dict[str, Algorithm] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        entry = getattr(importlib.import_module(f"{__name__}.{info.name}"), "ALGORITHM", None)
        if not isinstance(entry, Algorithm):
            raise TypeError(f"{__name__}.{info.name} defines no ALGORITHM entry")
        if entry.name in found:
            raise ValueError(f"two registry entries are named {entry.name!r}")
        found[entry.name] = entry
    return {DEFAULT: found.pop(DEFAULT), **found}


ALGORITHMS: dict[str, Algorithm] = _discover()


def get_algorithm(name: str) -> Algorithm:
    """The entry named ``name``; an unknown name is a ``ConfigError`` listing the known ones."""
    choice("algo.name", name, ALGORITHMS)
    return ALGORITHMS[name]


__all__ = ["ALGORITHMS", "DEFAULT", "get_algorithm"]
