"""The layering of docs/architecture.md, checked on the source: who may import whom inside buv,
and no algorithm named outside the algorithm registry."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from buv.algorithms import ALGORITHMS

BUV = Path(__file__).resolve().parents[1] / "buv"
FOUNDATION = {"seeding", "validation"}  # import nothing from buv; anyone may import them
# A lower layer and the packages it may import (besides itself and FOUNDATION). Any other
# top-level module of buv is the application layer (config, train, training, eval, experiments,
# report, bench, ...), which may import every layer.
ALLOWED = {
    "sim": set(),
    "transforms": {"sim"},
    "envs": {"sim", "transforms"},
    "evaluation": {"sim", "envs"},
    "control": {"sim", "transforms", "envs", "evaluation"},
    "models": set(),
    "algorithms": {"models"},
    "policy": set(),
    "replay": set(),
    **{name: set() for name in FOUNDATION},
}
APPLICATION = None  # marker: unrestricted


def _layer(path: Path) -> str:
    rel = path.relative_to(BUV).with_suffix("")
    return rel.parts[0] if rel.parts[0] != "__init__" else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, buv top-level package) of every absolute import of buv in ``path``, wherever it is
    written (module level, inside functions, under TYPE_CHECKING)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "buv":
                out.append((node.lineno, parts[1] if len(parts) > 1 else "__init__"))
    return out


SOURCES = sorted(BUV.rglob("*.py"))


def test_every_lower_layer_exists():
    present = {_layer(p) for p in SOURCES}
    assert set(ALLOWED) <= present


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(BUV)))
def test_modules_import_only_the_layers_below_them(path):
    layer = _layer(path)
    allowed = ALLOWED.get(layer, APPLICATION)
    if allowed is APPLICATION:
        return
    allowed = allowed | {layer} | (set() if layer in FOUNDATION else FOUNDATION)
    bad = [f"line {line}: buv.{dep}" for line, dep in _imports(path) if dep not in allowed]
    assert not bad, f"buv.{layer} may import only {sorted(allowed)}; {path.name} imports {bad}"


def test_the_layering_check_catches_a_forbidden_import(tmp_path):
    fake = BUV / "models" / "_probe.py"  # where it would live; parsed from tmp_path
    src = tmp_path / "_probe.py"
    src.write_text("def f():\n    from buv.algorithms import Learner\n")
    deps = {dep for _, dep in _imports(src)}
    assert deps == {"algorithms"} and "algorithms" not in ALLOWED[_layer(fake)]


def _string_constants(tree: ast.AST) -> list[tuple[int, str]]:
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef,
                                       ast.AsyncFunctionDef))
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings]


REGISTRY = BUV / "algorithms" / "registry"


@pytest.mark.parametrize("path", [p for p in SOURCES if REGISTRY not in p.parents],
                         ids=lambda p: str(p.relative_to(BUV)))
def test_no_code_outside_the_registry_names_an_algorithm(path):
    names = set(ALGORITHMS)
    found = [(line, s) for line, s in _string_constants(ast.parse(path.read_text()))
             if s.lower() in names]
    assert not found, f"{path.name} names algorithms {found}: read the registry entry instead"
