"""The console scripts of ``pip install -e .``: ``buv-train``, ``buv-eval``, ``buv-report`` and
``buv-export`` are ``python -m buv.train`` (``buv.eval``, ``buv.report``, ``buv.export``) under a
name of their own, which is what Hydra's tab completion needs:
``eval "$(buv-train -sc install=bash)"`` (it completes an installed command, not ``python -m``).
"""

from __future__ import annotations

import importlib.util
import sys


def _run(module: str) -> None:
    """Run ``module`` as ``python -m`` would, as ``__main__`` (its dataclasses' annotations resolve
    in its own globals), but leave ``sys.argv[0]`` the script's name: Hydra's completion reads it
    (``runpy.run_module(alter_sys=True)`` would replace it by the module's file)."""
    spec = importlib.util.find_spec(module)
    if spec.submodule_search_locations is not None:  # a package: python -m runs its __main__
        module = f"{module}.__main__"
        spec = importlib.util.find_spec(module)
    main = importlib.util.module_from_spec(spec)
    main.__name__ = "__main__"
    sys.modules["__main__"] = main
    exec(spec.loader.get_code(module), main.__dict__)


def train() -> None:
    _run("buv.train")


def evaluate() -> None:
    _run("buv.eval")


def report() -> None:
    _run("buv.report")


def export() -> None:
    _run("buv.export")
