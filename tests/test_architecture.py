"""The layering of docs/architecture.md, checked on the source: who may import whom inside buv,
and no algorithm named outside the algorithm registry."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from buv.algorithms import ALGORITHMS

BUV = Path(__file__).resolve().parents[1] / "buv"
FOUNDATION = {"lazy", "seeding", "validation"}  # import nothing from buv; anyone may import them
# A lower layer and the packages it may import (besides itself and FOUNDATION).
ALLOWED = {
    "sim": set(),
    "control": {"sim"},
    "transforms": {"sim", "control"},  # control: the residual action space's PID
    "envs": {"sim", "transforms"},
    "evaluation": {"sim", "envs"},
    "models": set(),
    "algorithms": {"models"},
    "policy": set(),
    "replay": set(),
    **{name: set() for name in FOUNDATION},
}
APPLICATION = None  # marker: a top-level package that is not a lower layer

# The application floor above them (docs/architecture.md, "Application"): each unit, named by a
# dotted module prefix (a module belongs to the unit of its longest matching prefix), and the
# units it may import besides itself, the lower layers and the foundation. Bottom to top: the
# schema and the parts the commands drive; the runs (a library function and its command); the
# commands over runs and parts. The map is checked to be acyclic: nothing imports back up.
FLOOR = {
    # the schema (buv.conf: its YAML) and the parts
    "config": {"conf"},  # the help template's resolver (buv.conf.algorithms_column)
    "conf": set(),
    "training": set(),  # the training run's parts: collection, logging, checkpoints, run dirs
    "training.loop": {"config", "training"},  # Algorithm 1 over the parts (buv.train runs it)
    "load": {"config", "training"},  # a trained policy back from a run dir or .pt
    "experiments": {"load"},  # scenarios, controllers, outputs, studies, plots, video, tune_pid
    "report": set(),  # a sweep's runs, their statistics, figures and report.md
    # the runs: python -m buv.train, buv.eval, buv-export
    "train": {"config", "training", "training.loop"},
    "eval": {"experiments"},
    "export": {"config", "load"},
    "api": {"conf", "config", "load", "train"},  # buv.compose_config, buv.train_policy
    # the commands over them
    "experiments.results": {"conf", "config", "eval", "report"},
    "experiments.table3": {"experiments"},
    "experiments.gompertz": {"experiments"},
    "report.cli": {"config", "experiments", "report"},  # the schema's defaults fill keys old runs lack
    "report.claims": {"conf", "experiments", "report"},  # the presets and the studies it recomputes
    "report.__main__": {"report.cli"},
    "bench": {"__init__", "conf", "config", "report", "train", "training"},  # training: the device check
    "cli": {"conf"},  # runs each command by its module's name; --help from buv.conf
    "__init__": {"api", "load"},  # the public API
}


def _layer(path: Path) -> str:
    rel = path.relative_to(BUV).with_suffix("")
    return rel.parts[0] if rel.parts[0] != "__init__" else "__init__"


def _imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, dotted module below buv) of every absolute import of buv in ``path``, wherever it is
    written (module level, inside functions, under TYPE_CHECKING); ``from buv import x`` counts
    as ``x`` when ``x`` is a module of buv, ``import buv`` as ``__init__``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "buv":
                names = [f"buv.{a.name}" if _is_module(a.name) else "buv" for a in node.names]
            else:
                names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "buv":
                out.append((node.lineno, ".".join(parts[1:]) or "__init__"))
    return out


def _is_module(name: str) -> bool:
    return (BUV / f"{name}.py").is_file() or (BUV / name / "__init__.py").is_file()


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, buv top-level package) of every absolute import of buv in ``path``."""
    return [(line, mod.split(".")[0]) for line, mod in _imported_modules(path)]


def _module(path: Path) -> str:
    """``buv/report/cli.py`` -> ``report.cli``; ``buv/bench/__init__.py`` -> ``bench``."""
    parts = path.relative_to(BUV).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def _unit(module: str) -> str | None:
    """The application unit of a dotted module (its longest prefix in FLOOR), None below it."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in FLOOR:
            return ".".join(parts[:n])
    return None


def _floor_violations(path: Path, module: str) -> list[str]:
    """The imports of ``path`` (as the module ``module``) that FLOOR does not allow."""
    unit = _unit(module)
    allowed = FLOOR[unit] | {unit}
    return [f"line {line}: buv.{dep}" for line, dep in _imported_modules(path)
            if _unit(dep) is not None and _unit(dep) not in allowed]


SOURCES = sorted(BUV.rglob("*.py"))


def test_every_lower_layer_exists():
    present = {_layer(p) for p in SOURCES}
    assert set(ALLOWED) <= present


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(BUV)))
def test_modules_import_only_the_layers_below_them(path):
    layer = _layer(path)
    allowed = ALLOWED.get(layer, APPLICATION)
    if allowed is APPLICATION:
        assert layer in FLOOR or _unit(_module(path)) is not None, \
            f"buv.{layer} is neither a lower layer nor a unit of the application floor (FLOOR)"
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


APP_SOURCES = [p for p in SOURCES if _unit(_module(p)) is not None]


@pytest.mark.parametrize("path", APP_SOURCES, ids=lambda p: str(p.relative_to(BUV)))
def test_the_application_floor_imports_only_downwards(path):
    module = _module(path)
    bad = _floor_violations(path, module)
    assert not bad, (f"buv.{module} (unit {_unit(module)}) may import only "
                     f"{sorted(FLOOR[_unit(module)])} of the application floor; it imports {bad}")


def test_the_application_floor_has_no_cycle():
    """Kahn's algorithm over FLOOR: every unit leaves, so no unit can reach itself."""
    deps = {unit: set(allowed) for unit, allowed in FLOOR.items()}
    assert all(d in FLOOR for allowed in deps.values() for d in allowed)
    while deps:
        ready = [unit for unit, d in deps.items() if not d]
        assert ready, f"a cycle among {sorted(deps)}"
        for unit in ready:
            del deps[unit]
        for d in deps.values():
            d.difference_update(ready)


@pytest.mark.parametrize(("module", "source"), [
    ("experiments.studies", "from buv.eval import json_safe\n"),  # the loop this floor broke
    ("report.runs", "def f():\n    from buv.experiments.studies import report_study\n"),
    ("training.collect", "import buv.train\n"),
    ("config", "from buv.training.collect import WarmupPolicy\n"),
    ("experiments.scenarios", "from buv import eval\n"),
])
def test_the_floor_check_catches_a_back_import(tmp_path, module, source):
    src = tmp_path / "_probe.py"
    src.write_text(source)
    assert _floor_violations(src, module)


def test_the_schema_and_the_commands_import_no_torch():
    """``buv.config`` (the schema Hydra composes, completes and reports errors from), the
    modules ``python -m buv.train`` and ``buv.eval`` run, and what ``buv.eval`` checks before it
    evaluates (the scenario names, the checkpoint paths, ``env_config``) import no torch,
    TensorDict or TorchRL: each section comes from its package's torch-free config module
    (``buv.<package>.config``), the packages' ``__init__`` import the rest on first use, and the
    commands import the run once the config is valid."""
    heavy = ("torch", "tensordict", "torchrl")
    code = ("import sys, buv.config, buv.train, buv.eval, buv.experiments.scenarios, "
            "buv.experiments.checkpoint_args; from buv.envs import env_config; "
            f"print(' '.join(m for m in {heavy!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=BUV.parent, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == [], (
        f"importing the schema or a command imports {proc.stdout.split()}: find the module with "
        "python -X importtime -c 'import buv.config' and make that import lazy")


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
