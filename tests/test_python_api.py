"""Training from Python: ``buv.compose_config`` gives the command line's config, and the README's
example (train, load, drive the gymnasium env with ``predict``) runs as written, on a tiny budget."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import ROOT

import buv
import buv.api
from buv.config import ConfigError

README = ROOT / "README.md"
TINY = ["total_frames=256", "num_envs=4", "collector.frames_per_batch=128",
        "collector.init_frames=128", "eval.interval_frames=128", "algo.batch_size=32",
        "eval.pid_baseline=false", "eval.validation_starts=4", "logger.progress_bar=false"]


def test_compose_config_is_the_command_lines_config():
    cfg = buv.compose_config(["algo=td3", "seed=3"])
    assert cfg.algo.name == "td3" and cfg.seed == 3
    assert cfg.replay.n_steps == 3 and cfg.algo.gamma == 0.98  # buv/conf/config.yaml's tuned values
    assert buv.compose_config(["experiment=method1"]).replay.n_steps == 1  # a preset
    with pytest.raises(ConfigError, match="total_frame"):
        buv.compose_config(["+total_frame=5"])
    with pytest.raises(ConfigError, match="list of strings"):
        buv.compose_config("algo=td3")


def test_train_policy_refuses_what_it_cannot_return_before_running(tmp_path):
    with pytest.raises(ConfigError, match="checkpoint.enabled"):
        buv.train_policy([*TINY, "checkpoint.enabled=false"], tmp_path / "run")
    with pytest.raises(ConfigError, match="config must be"):
        buv.train_policy(42, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    (code,) = [b for b in blocks if "buv.train_policy" in b]
    compose = buv.api.compose_config
    monkeypatch.setattr(buv.api, "compose_config", lambda ov=(): compose([*ov, *TINY]))
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, str(README), "exec"), ns)
    policy, actions = ns["policy"], ns["actions"]
    assert policy.config.algo.name == "td3" and policy.config.seed == 1
    assert policy.info["train_eval"]["eval/episodes"] == 4  # best.pt's evaluation
    assert isinstance(actions, np.ndarray) and actions.shape == (8, 2)
    assert isinstance(ns["obs"], np.ndarray)
    run = tmp_path / "runs" / "td3-s1"
    assert (run / ".hydra" / "config.yaml").is_file() and (run / "metrics.csv").is_file()
    assert not (run / ".hydra" / "overrides.yaml").exists()  # a TrainConfig: no overrides
    from buv.report.runs import find_runs  # buv-report takes the run

    assert [r.algo for r in find_runs(run)] == ["td3"]
