"""The console scripts: declared in pyproject.toml and resolvable; an installed ``buv-train``
tab-completes groups and keys through Hydra's bash completion; its ``--help`` is short, lists every
training group and leaves out the evaluation-only ones."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from conftest import cli_env, run_m

import buv.conf
from buv.algorithms import ALGORITHMS

ROOT = Path(__file__).resolve().parents[1]
CONF = Path(buv.conf.__file__).parent
SCRIPTS = {"buv-train": "buv.cli:train", "buv-eval": "buv.cli:evaluate",
           "buv-report": "buv.cli:report", "buv-export": "buv.cli:export"}
EVAL_ONLY_GROUPS = ("eval", "fig7_algo", "table2_method")


def declared_scripts() -> dict[str, str]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def test_pyproject_declares_the_four_console_scripts_and_each_resolves():
    assert declared_scripts() == SCRIPTS
    for target in SCRIPTS.values():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func))


def test_installed_metadata_has_the_same_console_scripts():
    try:
        eps = {ep.name: ep.value for ep in metadata.entry_points(group="console_scripts")
               if ep.dist is not None and ep.dist.name == "buv"}
    except metadata.PackageNotFoundError:
        eps = {}
    if not eps:
        pytest.skip("buv is not pip-installed with its scripts here (pip install -e . adds them)")
    assert eps == SCRIPTS


@pytest.fixture(scope="module")
def bin_dir(tmp_path_factory) -> Path:
    """A ``buv-train`` as pip writes it for ``pip install -e .``: the entry point under its name."""
    d = tmp_path_factory.mktemp("bin")
    for name, target in SCRIPTS.items():
        module, func = target.split(":")
        path = d / name
        path.write_text(f"#!{sys.executable}\nimport sys\nfrom {module} import {func}\n"
                        f"if __name__ == '__main__':\n    sys.exit({func}())\n")
        path.chmod(0o755)
    return d


def run_script(bin_dir: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    full_env = cli_env(PATH=f"{bin_dir}:{os.environ['PATH']}", **env)
    proc = subprocess.run(list(args), cwd=ROOT, env=full_env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def test_bash_tab_completion_of_an_installed_buv_train_offers_groups_and_keys(bin_dir):
    complete = ('eval "$(buv-train -sc install=bash)"; COMP_LINE="buv-train $WORD"; '
                'COMP_POINT=${#COMP_LINE}; COMP_WORDS=(buv-train "$WORD"); COMP_CWORD=1; '
                'hydra_bash_completion; echo "${COMPREPLY[@]}"')
    out = run_script(bin_dir, "bash", "-c", complete, WORD="algo=").stdout.split()
    assert out == [f"algo={name}" for name in sorted(ALGORITHMS)]  # the YAMLs, not the schemas
    out = run_script(bin_dir, "bash", "-c", complete, WORD="algo.actor").stdout.split()
    assert out == ["algo.actor_lr="]


def test_train_help_is_short_lists_every_training_group_and_no_evaluation_group(bin_dir):
    text = run_script(bin_dir, "buv-train", "--help").stdout
    assert len(text.splitlines()) < 45
    assert "buv/config.py" in text  # where the keys are documented
    lines = {line.split("=")[0].strip(): line for line in text.splitlines() if "=" in line}
    groups = sorted(p.name for p in CONF.iterdir()
                    if p.is_dir() and p.name != "hydra" and p.name not in EVAL_ONLY_GROUPS)
    for group in groups:
        assert group in lines, f"add group {group!r} to buv/conf/hydra/help/train.yaml"
        for option in sorted(p.stem for p in (CONF / group).glob("*.yaml")):
            if not (group == "experiment" and option.startswith("method")):
                assert option in lines[group], \
                    f"add {group}={option} to buv/conf/hydra/help/train.yaml"
    for group in EVAL_ONLY_GROUPS:
        assert group not in lines


@pytest.mark.parametrize("script,expect", [("buv-eval", "controller"),
                                           ("buv-report", "sweep_dir")])
def test_eval_and_report_scripts_run_their_modules(bin_dir, script, expect):
    assert expect in run_script(bin_dir, script, "--help").stdout


@pytest.mark.parametrize("script,func,module", [("buv-train", "train", "buv.train"),
                                                ("buv-eval", "evaluate", "buv.eval")])
def test_help_is_hydras_text_answered_before_torch_is_imported(script, func, module):
    """``buv-train --help`` / ``buv-eval --help`` print exactly what Hydra prints for the module,
    from buv.conf alone: torch (and the training stack) is never imported to answer."""
    fast = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.argv = [{script!r}, '--help']; import buv.cli; "
         f"buv.cli.{func}(); sys.exit(3 if 'torch' in sys.modules else 0)"],
        cwd=ROOT, env=cli_env(), capture_output=True, text=True, timeout=120)
    assert fast.returncode == 0, ("torch was imported" if fast.returncode == 3 else fast.stderr)
    hydra = run_m(module, "--help", timeout=120)
    assert hydra.returncode == 0, hydra.stderr[-3000:]
    assert fast.stdout == hydra.stdout and script in fast.stdout.splitlines()[0]


# torch, TensorDict and TorchRL made unimportable, then python -m <module> <args>
TORCHLESS = ("import runpy, sys; sys.modules.update(torch=None, tensordict=None, torchrl=None); "
             "sys.argv = [{module!r}, *{args!r}]; "
             "runpy.run_module({module!r}, run_name='__main__', alter_sys=True)")


@pytest.mark.parametrize("module,args,code,expect", [
    ("buv.train", ["algo.gamma=abc"], 1, "Error merging override algo.gamma=abc\nValue 'abc' of "
     "type 'str' could not be converted to Float\n    full_key: algo.gamma\n"),
    ("buv.train", ["algo=nope"], 1, "In 'config': Could not find 'algo/nope'\n\nAvailable options "
     "in 'algo':\n" + "".join(f"\t{name}\n" for name in sorted(ALGORITHMS))),
    ("buv.train", ["algo.gama=0.9"], 1, "Could not override 'algo.gama'.\nTo append to your config "
     "use +algo.gama=0.9\nKey 'gama' not in 'DDPGConfig'\n"),
    ("buv.train", ["algo.gamma=2"], 2, "error: algo.gamma=2.0 is not allowed: algo.gamma must be a "
     "finite number in (0, 1] (eq. 8)\n"),
    ("buv.train", ["num_envs=3"], 2, "error: collector.frames_per_batch=256 is not allowed: "
     "collector.frames_per_batch must be a multiple of num_envs=3\n"),  # a cross-section check
    ("buv.eval", ["episodes=abc"], 1, "Error merging override episodes=abc\nValue 'abc' of type "
     "'str' could not be converted to Integer\n"),
    ("buv.eval", ["pid.p_r=-1"], 1, "eval error: pid.p_r=-1.0 is not allowed: pid.p_r must be a "
     "finite number >= 0"),
    ("buv.eval", ["scenarios=[nope]"], 1, "eval error: unknown scenario 'nope'; known scenarios: "
     "static, line, random_walk, push, push_line, state_disturbance, control_disturbance, "
     "perturbed (or 'all')\n"),
    ("buv.eval", ["checkpoint=/no/such/run"], 1, "eval error: checkpoint='/no/such/run': no such "
     "run dir or checkpoint file\n"),
])
def test_config_errors_answer_before_torch_is_imported(tmp_path, module, args, code, expect):
    """A composition error (a wrong type, an unknown option or key: Hydra's message) and a value
    ``load_config`` refuses are reported, word for word, with torch, TensorDict and TorchRL
    unimportable: the schema and the command line import none of them before the config is
    valid (importing one would fail the run with an ImportError instead)."""
    proc = subprocess.run([sys.executable, "-c", TORCHLESS.format(module=module, args=args)],
                          cwd=tmp_path, env=cli_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == code, proc.stderr[-3000:]
    assert expect in proc.stderr, proc.stderr[-3000:]
    assert "ImportError" not in proc.stderr and "ModuleNotFoundError" not in proc.stderr


@pytest.mark.parametrize("module,line,expect", [
    ("buv.train", "buv-train algo=", [f"algo={name}" for name in sorted(ALGORITHMS)]),
    ("buv.train", "buv-train algo.actor", ["algo.actor_lr="]),
    ("buv.eval", "buv-eval scenar", ["scenarios."]),
])
def test_tab_completion_answers_before_torch_is_imported(tmp_path, module, line, expect):
    """Hydra's completion query (what ``hydra_bash_completion`` asks ``buv-train -sc
    query=bash``) answers from the schema with torch, TensorDict and TorchRL unimportable."""
    proc = subprocess.run([sys.executable, "-c",
                           TORCHLESS.format(module=module, args=["-sc", "query=bash"])],
                          cwd=tmp_path, env=cli_env(COMP_LINE=line), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == expect


@pytest.mark.parametrize("args,code", [(["--help"], 0), (["--last-k", "x", "d"], 2)])
def test_report_help_and_usage_errors_answer_before_torch_is_imported(args, code):
    """``buv-report`` builds its command line from buv.report.config alone: the statistics,
    matplotlib and torch are imported once the arguments parse."""
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; sys.modules.update(torch=None, matplotlib=None); "
         f"sys.argv = ['buv-report', *{args!r}]; import buv.cli; buv.cli.report()"],
        cwd=ROOT, env=cli_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == code, proc.stderr[-3000:]
    assert "usage: buv-report" in proc.stdout + proc.stderr
    assert "ModuleNotFoundError" not in proc.stderr and "ImportError" not in proc.stderr


def test_eval_help_lists_what_where_and_what_it_writes_and_no_training_group(bin_dir):
    text = run_script(bin_dir, "buv-eval", "--help").stdout
    for key in ("controller=", "checkpoint=", "scenarios=", "eval=", "gompertz=", "video=true",
                "metrics.json", "summary.md"):
        assert key in text, key
    for group in ("algo=", "supervision=", "replay=", "exploration=", "target_update="):
        assert group not in text, group


@pytest.mark.parametrize("script", ["buv-report", "buv-export"])
def test_every_usage_line_names_its_console_script(bin_dir, script):
    text = run_script(bin_dir, script, "--help").stdout
    assert text.lstrip().startswith(f"usage: {script}") or text.lstrip().startswith(f"``{script}"), \
        text[:200]
