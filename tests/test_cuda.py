"""``device=cuda`` end to end: the batched simulator, the transforms, the replay buffer and the
learner on the GPU. Skipped where CUDA is absent (the CPU suite covers the same code on CPU)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import buv

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
ROOT = Path(__file__).resolve().parents[1]


def test_env_rollout_with_partial_resets_stays_on_the_gpu():
    env = buv.make_env(256, device="cuda", seed=0, task={"max_steps": 5}, disturbance={
        "state": {"enabled": True}, "control": {"enabled": True}, "push": {"enabled": True}})
    td = env.rollout(12, break_when_any_done=False)  # resets at steps 5 and 10
    for key in ("observation", "vehicle_pose", "reward", "episode_reward", "step_count"):
        assert td["next", key].device.type == "cuda", key
    assert torch.isfinite(td["next", "observation"]).all()
    assert (td["step_count"][:, 5] == 0).all()  # every vehicle was reset after its 5th step


def test_learner_update_and_priorities_on_the_gpu():
    from buv.algorithms import Learner
    from buv.bench.train import LOOP_OVERRIDES, filled_buffer, train_config

    for algo in buv.algorithms.ALGORITHMS:
        cfg = train_config(algo, [*LOOP_OVERRIDES, "device=cuda", "replay.size=2000"])
        spec = buv.make_env(1, cfg=cfg.env, device="cuda").action_spec
        entry = buv.algorithms.get_algorithm(algo)
        learner = Learner(cfg.algo, cfg.target_update, entry.make_actor(cfg.model, spec, "cuda"),
                          entry.make_critic(cfg.model, "cuda"), spec)
        rb = filled_buffer(cfg, 1000, torch.Generator().manual_seed(0))
        sample = rb.sample()
        metrics = learner.update(sample)
        rb.update_tensordict_priority(sample)
        assert sample["td_error"].device.type == "cuda", algo
        assert torch.isfinite(metrics["loss_critic"]), algo


def test_train_cli_runs_on_cuda(tmp_path):
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    proc = subprocess.run(
        [sys.executable, "-m", "buv.train", "device=cuda", "num_envs=64", "total_frames=1024",
         "collector.frames_per_batch=256", "collector.init_frames=256", "logger=none",
         "logger.progress_bar=false", "eval.interval_frames=512", f"hydra.run.dir={tmp_path}"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "checkpoints" / "last.pt").is_file()


def test_bench_scale_runs_the_env_and_train_rows_on_the_gpu(capsys):
    """Issue 22's device check at tiny sizes: every buv row on the GPU, the floors there too."""
    from buv.bench import main
    from buv.bench.floor import FLOORS, random_batch
    from buv.bench.train import LOOP_OVERRIDES, train_config

    for algo, floor_cls in FLOORS.items():
        cfg = train_config(algo, LOOP_OVERRIDES)
        floor = floor_cls(cfg.algo, cfg.target_update, cfg.model, "cuda")
        td = floor.update(*random_batch(64, cfg.model, torch.Generator().manual_seed(0), "cuda"))
        assert td.device.type == "cuda" and all(p.device.type == "cuda"
                                                for p in floor.actor.parameters()), algo
    assert main(["scale", "--sizes", "256", "--compile", "--budget", "12800", "--batches", "64",
                 "--algos", "ddpg", "sac", "--seconds", "0.05", "--loop-batch", "64",
                 "--loop-envs", "64", "--loop-frames", "256"]) == 0
    out = capsys.readouterr().out
    assert "env on cuda" in out and "train on cuda, batch 64, the loop at 64 vehicles" in out
    assert out.count("| ddpg | 64 |") == 1 and out.count("| sac | 64 |") == 1
