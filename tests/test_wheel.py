"""A regular install works outside the repository: the sdist carries what a user needs, the wheel
built from it carries the Hydra configuration (``buv/conf``) and ``py.typed``, and, installed
into a fresh venv, its four console scripts train, evaluate, report and export from a directory
that is not the checkout.

To stay fast and offline the fresh venv gets no second copy of the stack: ``buv`` itself is
installed from the wheel with ``--no-deps`` (by this interpreter's pip, ``pip --python``), and a
``.pth`` file in the venv's site-packages appends this interpreter's site-packages (torch,
TorchRL, Hydra, ...) to ``sys.path``. Python processes only the ``.pth`` files of a venv's own
site-packages, not those of a directory a ``.pth`` adds, so the editable install of the checkout
that this interpreter may carry stays off, and the venv's own ``buv`` (the wheel's) comes first;
the test checks that it is the one imported."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TINY = ["num_envs=4", "total_frames=128", "collector.frames_per_batch=64",
        "collector.init_frames=64", "algo.batch_size=32", "env.task.max_steps=30",
        "eval.interval_frames=128", "eval.validation_starts=4", "eval.pid_baseline=false",
        "logger=none", "logger.progress_bar=false"]


def _run(cmd: list, cwd: Path, env: dict, timeout: int = 180) -> str:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    return proc.stdout + proc.stderr


def test_the_wheel_installed_in_a_fresh_venv_trains_evaluates_reports_and_exports(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SLURM_CPUS_PER_TASK")}
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", HYDRA_FULL_ERROR="1")
    dist = tmp_path / "dist"

    # the sdist, as `python -m build` makes it first
    _run([sys.executable, "-c", "import sys; from setuptools import build_meta as b; "
          "print(b.build_sdist(sys.argv[1]))", dist], ROOT, env)
    sdist = next(dist.glob("buv-*.tar.gz"))
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
        tar.extractall(tmp_path / "src", filter="data")
    for need in ("buv/conf/config.yaml", "buv/conf/algo/ddpg.yaml", "buv/conf/eval.yaml",
                 "buv/py.typed", "README.md", "constraints.txt", "examples/deploy.py",
                 "docs/architecture.md", "pyproject.toml"):
        assert need in names, f"the sdist lacks {need}"
    assert not any(n.startswith("tests/") for n in names)

    # the wheel, built from the sdist
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
          "-w", dist, next((tmp_path / "src").iterdir())], tmp_path, env)
    wheel = next(dist.glob("buv-*.whl"))
    files = set(zipfile.ZipFile(wheel).namelist())
    assert {"buv/py.typed", "buv/conf/config.yaml", "buv/conf/hydra/help/train.yaml",
            "buv/conf/experiment/paper.yaml"} <= files
    assert sum(f.startswith("buv/conf/") and f.endswith(".yaml") for f in files) == len(
        list((ROOT / "buv" / "conf").rglob("*.yaml")))

    # a fresh venv: buv from the wheel, the stack from this interpreter's site-packages
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env)
    bin_dir = venv / "bin"
    site = Path(_run([bin_dir / "python", "-c", "import sysconfig; print(sysconfig.get_paths()"
                      "['purelib'])"], tmp_path, env).strip())
    stack = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_buv_test_stack.pth").write_text("\n".join(sorted(stack)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", bin_dir / "python", "install", "--quiet",
          "--no-deps", wheel], tmp_path, env)
    where = _run([bin_dir / "python", "-c", "import importlib.util; "
                  "print(importlib.util.find_spec('buv').origin)"], tmp_path, env)
    assert Path(where.strip()).is_relative_to(site), where

    # the console scripts, from a directory outside the repository
    work = tmp_path / "work"
    work.mkdir()
    _run([bin_dir / "buv-train", "hydra.run.dir=run", *TINY], work, env)
    assert (work / "run" / "checkpoints" / "best.pt").is_file()
    _run([bin_dir / "buv-eval", "checkpoint=run", "hydra.run.dir=eval", "test_starts=2",
          "episodes=1", "max_steps=20", "plots=false"], work, env)
    assert (work / "eval" / "metrics.json").is_file()
    _run([bin_dir / "buv-report", "run", "--out", "report", "--resamples", "50"], work, env)
    assert (work / "report" / "report.md").is_file()
    _run([bin_dir / "buv-export", "run", "format=torchscript", "out=policy.pt"], work, env)
    assert (work / "policy.pt").is_file() and (work / "policy.json").is_file()
