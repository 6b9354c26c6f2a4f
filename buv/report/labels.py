"""Short names for the figures' configurations: a group of ``buv.report.runs`` (its overrides, e.g.
``+fig7_algo=ddpg supervision=pid``) -> what a reader of the paper calls it ("DDPG + PID").

The algorithm (``algo=``, ``+fig7_algo=``) comes first, then the supervision ("+ PID"), Table I's
method presets (``experiment=method4``, ``+table2_method=method4``: "Method 4"), any other preset by
its name; an override with no short name stays as written. The report's tables keep the
overrides themselves (the command that reproduces a row).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from buv.algorithms import ALGORITHMS

ALGORITHM_KEYS = ("algo", "fig7_algo")
METHOD_KEYS = ("experiment", "table2_method")

__all__ = ["short_label", "short_labels"]


def short_label(group: str) -> str:
    """One group's short name (see the module docstring)."""
    algo, supervision, rest, named = None, None, [], False
    for token in group.split():
        key, sep, value = token.lstrip("+~").partition("=")
        if not sep:
            rest.append(token)
        elif key in ALGORITHM_KEYS:
            algo = ALGORITHMS[value].title if value in ALGORITHMS else value
        elif key == "supervision" and value in ("pid", "none"):
            supervision = value == "pid"
        elif key in METHOD_KEYS and re.fullmatch(r"method\d+", value):
            rest.append(f"Method {value[len('method'):]}")
        elif key in METHOD_KEYS:
            rest.append(value)
        else:
            rest.append(token.lstrip("+"))
            continue
        named = named or sep == "="
    if not named:  # nothing with a short name: the overrides as written
        return group
    head = []
    if algo is not None:
        head.append(algo + (" + PID" if supervision else ""))
    elif supervision is not None:
        head.append("PID supervision" if supervision else "no supervision")
    return ", ".join(head + rest) or group


def short_labels(groups: Iterable[str]) -> dict[str, str]:
    """group -> short name, for all of a report's groups at once; where two groups would share a
    short name, both keep their overrides."""
    groups = list(groups)
    short = {g: short_label(g) for g in groups}
    taken = [s for s in short.values()]
    return {g: s if taken.count(s) == 1 else g for g, s in short.items()}
