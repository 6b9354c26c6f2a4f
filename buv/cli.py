"""The console scripts of ``pip install -e .``: ``buv-train``, ``buv-eval``, ``buv-report`` and
``buv-export`` are ``python -m buv.train`` (``buv.eval``, ``buv.report``, ``buv.export``) under a
name of their own, which is what Hydra's tab completion needs:
``eval "$(buv-train -sc install=bash)"`` (it completes an installed command, not ``python -m``).

``--help`` is answered here, before the command's module (and torch with it) is imported:
``buv-train`` / ``buv-eval`` print their Hydra help template (``buv.conf.help_text``, the text
``python -m buv.train --help`` prints), ``buv-export`` its module's docstring.
"""

from __future__ import annotations

import ast
import importlib.util
import sys

HELP_FLAGS = ("-h", "--help")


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


def _asks_help() -> bool:
    return any(a in HELP_FLAGS for a in sys.argv[1:])


def _module_doc(module: str) -> str:
    """A module's docstring, read from its source without running it."""
    spec = importlib.util.find_spec(module)
    return ast.get_docstring(ast.parse(spec.loader.get_source(module))) or ""


def train() -> None:
    if _asks_help():
        from buv.conf import help_text

        print(help_text("train"))
        return
    _run("buv.train")


def evaluate() -> None:
    if _asks_help():
        from buv.conf import help_text

        print(help_text("eval"))
        return
    _run("buv.eval")


def report() -> None:
    _run("buv.report")


def export() -> None:
    if _asks_help():
        print(_module_doc("buv.export"))
        return
    _run("buv.export")
