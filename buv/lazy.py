"""Names a package exports but imports on first use (a module ``__getattr__``, PEP 562): what
pulls in torch, TorchRL or matplotlib stays out of the light paths that only need a package's
configs or its command line (``buv.config``'s schema, ``--help``, tab completion)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_names(package: str, names: Mapping[str, str]) -> Callable[[str], Any]:
    """The ``__getattr__`` of ``package``: ``names`` maps each lazily exported name to the module
    that defines it."""
    def __getattr__(name: str) -> Any:
        if name in names:
            return getattr(importlib.import_module(names[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
