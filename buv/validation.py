"""The one way a configuration value is checked, and the one message a bad value gets.

Every config dataclass has ``validate(prefix)``: it checks its own fields with the functions
below, naming each as ``{prefix}.{field}``, and passes ``{prefix}.{section}`` to its nested
sections, so that a message names the key exactly as the user spells it in that config
(``target_update.fa``, ``env.sim.vehicle.fin_lag`` under ``python -m buv.train``,
``sim.vehicle.fin_lag`` under ``buv.make_env``). An object is validated once, where it is built
from user input (``buv.config.load_config``, ``buv.envs.env_config``, ``buv.eval``'s config);
the components built from a validated config trust it.

A bad value raises ``ConfigError`` with the message::

    {key}={value!r} is not allowed: {key} must be {allowed}
"""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

__all__ = ["ConfigError", "PolicyLoadError", "check", "choice", "integer", "join", "number", "positive"]


class ConfigError(ValueError):
    """A configuration value that is not allowed; the message names the key."""


class PolicyLoadError(ValueError):
    """A checkpoint argument that cannot be turned into a policy (the message says why);
    ``buv.load``'s, here so that a path can be refused without torch."""


def join(prefix: str, name: str) -> str:
    """The full key of field ``name`` in the section at ``prefix`` ("" = the root)."""
    return f"{prefix}.{name}" if prefix else name


def check(key: str, value: Any, ok: bool, allowed: str) -> None:
    """Raise ``ConfigError`` naming ``key`` unless ``ok``; ``allowed`` completes "key must be"."""
    if not ok:
        raise ConfigError(f"{key}={value!r} is not allowed: {key} must be {allowed}")


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi}"
    return ""


def _in_range(v: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v <= lo if lo_open else v < lo):
        return False
    return not (hi is not None and (v >= hi if hi_open else v > hi))


def number(key: str, v: Any, lo: float | None = None, hi: float | None = None, *,
           lo_open: bool = False, hi_open: bool = False, none: bool = False,
           unit: str = "") -> None:
    """A finite real number (not a bool) in the given range; ``none=True`` also allows None.
    ``unit`` (e.g. "[s]") is appended to the message."""
    if none and v is None:
        return
    rng = _range_text(lo, hi, lo_open, hi_open)
    allowed = "a finite number" + (f" {rng}" if rng else "") + (f" {unit}" if unit else "")
    allowed += " or None" if none else ""
    check(key, v, _is_real(v) and math.isfinite(v) and _in_range(v, lo, hi, lo_open, hi_open),
          allowed)


def positive(key: str, v: Any, *, unit: str = "", none: bool = False) -> None:
    """A finite number > 0."""
    number(key, v, 0, lo_open=True, unit=unit, none=none)


def integer(key: str, v: Any, lo: int | None = None, hi: int | None = None) -> None:
    """An integer (not a bool) in [lo, hi]."""
    rng = _range_text(lo, hi, False, False)
    check(key, v, isinstance(v, int) and not isinstance(v, bool) and _in_range(v, lo, hi, False,
                                                                                False),
          "an integer" + (f" {rng}" if rng else ""))


def choice(key: str, v: Any, options: Collection) -> None:
    """One of ``options``."""
    check(key, v, v in options, f"one of {tuple(options)}")
