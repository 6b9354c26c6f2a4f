"""Sweeps through every launcher that ships (Hydra's basic, joblib, submitit's local one), the Slurm
preset's composition, the Ray launcher and the Optuna search when their extras are installed."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import cli_env, run_m
from hydra import compose, initialize_config_module

import buv.config  # noqa: F401  (registers the schema Hydra composes against)
from buv.config import load_config

ROOT = Path(__file__).resolve().parents[1]
# Two updates' worth of frames: a sweep job starts, trains, evaluates and returns in a few seconds.
TINY = ["num_envs=4", "total_frames=64", "collector.frames_per_batch=32", "collector.init_frames=32",
        "algo.batch_size=32", "env.task.max_steps=30", "eval.interval_frames=64",
        "eval.pid_baseline=false", "checkpoint.enabled=false", "logger=csv",
        "logger.progress_bar=false"]


def sweep(*overrides: str, cwd: Path = ROOT, timeout: int = 300) -> subprocess.CompletedProcess:
    proc = run_m("buv.train", "-m", *overrides, *TINY, cwd=cwd, env=cli_env(HYDRA_FULL_ERROR="1"),
                 timeout=timeout)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-6000:]
    return proc


def compose_train(*overrides: str):
    with initialize_config_module(config_module="buv.conf", version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


def assert_two_jobs(sweep_dir: Path, launcher_target: str) -> None:
    hydra_cfg = yaml.safe_load((sweep_dir / "multirun.yaml").read_text())["hydra"]
    assert launcher_target in hydra_cfg["launcher"]["_target_"]
    for job, seed in ((0, 0), (1, 1)):
        assert yaml.safe_load((sweep_dir / str(job) / ".hydra" / "config.yaml").read_text())["seed"] == seed
        assert (sweep_dir / str(job) / "metrics.csv").read_text().count("\n") >= 2


# joblib (the default, through the local preset) runs in test_train_e2e's multirun test.
@pytest.mark.parametrize("launcher,target", [
    ("basic", "BasicLauncher"),
    ("submitit_local", "submitit_launcher.LocalLauncher"),
])
def test_every_local_launcher_runs_a_two_job_sweep(tmp_path, launcher, target):
    sweep(f"hydra/launcher={launcher}", "seed=0,1", f"hydra.sweep.dir={tmp_path}")
    assert_two_jobs(tmp_path, target)


@pytest.mark.parametrize("launcher,key", [
    ("local", "n_jobs"), ("basic", None), ("joblib", "n_jobs"), ("submitit_local", "timeout_min"),
    ("submitit_slurm", "partition"), ("slurm", "partition"),
])
def test_every_launcher_composes_with_the_training_config(launcher, key):
    cfg = compose_train(f"hydra/launcher={launcher}")
    assert key is None or key in cfg.hydra.launcher


def test_default_launcher_runs_two_jobs_at_once():
    launcher = compose_train().hydra.launcher
    assert "JoblibLauncher" in launcher._target_ and launcher.n_jobs == 2


def test_slurm_preset_sets_partition_time_cpus_and_torch_threads_from_the_job(monkeypatch):
    launcher = compose_train("hydra/launcher=slurm", "hydra.launcher.partition=gpu").hydra.launcher
    assert "SlurmLauncher" in launcher._target_
    assert (launcher.partition, launcher.timeout_min, launcher.cpus_per_task) == ("gpu", 60, 2)
    monkeypatch.delenv("SLURM_CPUS_PER_TASK", raising=False)
    assert load_config(compose_train("hydra/launcher=slurm")).num_threads == 1
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "8")  # what Slurm exports inside a job
    assert load_config(compose_train("hydra/launcher=slurm")).num_threads == 8


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None,
                    reason="the [ray] extra (hydra-ray-launcher) is not installed")
def test_ray_launcher_runs_a_two_job_sweep(tmp_path):
    sweep("hydra/launcher=ray", "+hydra.launcher.ray.init.num_cpus=2", "seed=0,1",
          f"hydra.sweep.dir={tmp_path}")
    assert_two_jobs(tmp_path, "RayLauncher")


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_optuna_sweeper") is None,
                    reason="the [optuna] extra (hydra-optuna-sweeper) is not installed")
def test_optuna_search_maximises_what_training_returns(tmp_path):
    sweep("hydra/sweeper=lr_search", "hydra/launcher=basic", "hydra.sweeper.n_trials=2",
          f"hydra.sweep.dir={tmp_path}")
    result = yaml.safe_load((tmp_path / "optimization_results.yaml").read_text())
    assert set(result["best_params"]) == {"algo.actor_lr", "algo.critic_lr", "algo.gamma"}
    assert 1e-4 <= result["best_params"]["algo.actor_lr"] <= 3e-3
    assert 0.0 <= result["best_value"] <= 1.0  # the final evaluation's success rate
    assert len([p for p in tmp_path.iterdir() if p.is_dir()]) == 2
