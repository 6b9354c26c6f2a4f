"""``python -m buv.train`` end to end, through the real CLI (subprocess, tiny budgets, Hydra
overrides): every algorithm with and without supervision, a joblib multirun, config errors before
training, bad checkpoints, and resuming a stopped run from its run dir."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import pytest
import torch
import yaml
from conftest import SAC_RUN, TINY, ok, run_train, tiny_run_overrides

from buv.algorithms import ALGORITHMS, DEFAULT
from buv.training.checkpoint import (
    BEST,
    LAST,
    CheckpointError,
    load_checkpoint,
    resolve_checkpoint,
    save_checkpoint,
)


def metrics(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "metrics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def assert_complete_run_dir(run_dir: Path, frames: int) -> dict:
    assert (run_dir / ".hydra" / "config.yaml").is_file()
    rows = metrics(run_dir)
    evals = [r for r in rows if r.get("eval/success_rate")]
    assert evals and all(0.0 <= float(r["eval/success_rate"]) <= 1.0 for r in evals)
    train_rows = [r for r in rows if r.get("perf/fps")]
    assert train_rows and float(train_rows[-1]["perf/updates"]) > 0
    assert {"train/supervised_fraction", "schedule/pro_t", "schedule/noise_std",
            "loss/loss_critic", "priority/td_error_max"} <= set(rows[0])
    last = load_checkpoint(run_dir)
    assert last["counters"]["frames"] == frames
    load_checkpoint(run_dir / "checkpoints" / BEST)
    assert not list((run_dir / "checkpoints").glob("*.tmp"))  # atomic writes leave no temp files
    return last


def test_per_step_supervision_decays_pro_t_per_control_step_of_the_loop(tmp_path):
    """supervision=pid_per_step: the logged PRO_t is 0.999^(frames / num_envs) (4 vehicles)."""
    run_dir = tmp_path / "run"
    ok(run_train("supervision=pid_per_step", "logger=csv", *TINY, f"hydra.run.dir={run_dir}"))
    rows = [r for r in metrics(run_dir) if r.get("schedule/pro_t")]
    assert rows
    for r in rows:
        assert float(r["schedule/pro_t"]) == pytest.approx(0.999 ** (int(r["frames"]) / 4), rel=1e-5)


@pytest.mark.parametrize("supervision", ["pid", "none"])
@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_every_algo_with_and_without_supervision_trains_end_to_end(trained_run, algo, supervision):
    logger = {(DEFAULT, "pid"): "logger=wandb", ("td3", "none"): "logger=tensorboard"}.get(
        (algo, supervision), "logger=csv")
    overrides = tiny_run_overrides(algo, supervision, logger)
    if overrides == SAC_RUN[:len(overrides)]:
        overrides = SAC_RUN  # the run load_policy and export share (a non-default actor too)
    run_dir = trained_run(*overrides)  # shared: read only
    last = assert_complete_run_dir(run_dir, frames=192)
    assert last["algo"] == algo
    rows = metrics(run_dir)
    supervised = [float(r["train/supervised_fraction"]) for r in rows if r.get("train/supervised_fraction")]
    if supervision == "none":
        assert max(supervised) == 0.0  # random warm-up, never the PID's action
    else:
        assert supervised[0] == 1.0  # PID warm-up frames
    assert any(r.get("pid/success_rate") for r in rows)  # the PID baseline, for comparison
    if logger == "logger=wandb":  # offline, under the run dir, its id the deterministic run name
        runs = list((run_dir / "wandb").glob("offline-run-*"))
        assert len(runs) == 1 and runs[0].name.endswith(f"{DEFAULT}-pid-static-s0-" + runs[0].name[-8:])
    if logger == "logger=tensorboard":  # event files under <run dir>/tensorboard
        assert list((run_dir / "tensorboard").rglob("events.out.tfevents.*"))


def test_multirun_sweeps_algorithms_through_the_joblib_launcher(tmp_path):
    sweep = tmp_path / "sweep"
    ok(run_train("-m", "algo=ddpg,td3", "logger=csv", *TINY, "eval.pid_baseline=false",
                 f"hydra.sweep.dir={sweep}", timeout=300))
    hydra_cfg = yaml.safe_load((sweep / "multirun.yaml").read_text())
    assert "joblib" in hydra_cfg["hydra"]["launcher"]["_target_"].lower()
    for i, algo in enumerate(["ddpg", "td3"]):
        assert load_checkpoint(sweep / str(i))["algo"] == algo
        assert metrics(sweep / str(i))


@pytest.mark.parametrize("override,message", [
    ("algo=ppo", "algo"),  # unknown algorithm (no such group option)
    ("algo.name=ppo", "algo.name"),  # unknown algorithm (schema value)
    ("algo.actor_lr=-0.001", "algo.actor_lr"),  # negative learning rate
    ("algo.critic_lr=fast", "algo.critic_lr"),  # wrong type
])
def test_bad_config_fails_before_training_with_a_message_naming_the_key(tmp_path, override, message):
    run_dir = tmp_path / "run"
    proc = run_train(override, "logger=csv", *TINY, f"hydra.run.dir={run_dir}", timeout=60)
    assert proc.returncode != 0
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (run_dir / "metrics.csv").exists() and not (run_dir / "checkpoints").exists()


def test_stopped_run_resumes_from_its_run_dir(tmp_path):
    run_dir = tmp_path / "run"
    ok(run_train("algo=td3", "logger=csv", *TINY, "eval.pid_baseline=false",
                 f"hydra.run.dir={run_dir}"))
    first = load_checkpoint(run_dir)
    # Resume with only the run dir and a larger budget: the run's own overrides (td3, the tiny
    # sizes) come back from .hydra/overrides.yaml and the output stays in the same dir.
    proc = ok(run_train(f"resume={run_dir}", "total_frames=320"))
    assert "resumed from" in (run_dir / "train.log").read_text()
    assert f"resume={run_dir}" in (run_dir / ".hydra" / "overrides.yaml").read_text()
    last = assert_complete_run_dir(run_dir, frames=320)
    assert last["algo"] == "td3"
    assert last["counters"]["run_name"] == first["counters"]["run_name"]  # same logger run / wandb id
    assert last["learner"]["num_updates"] > first["learner"]["num_updates"]
    assert last["counters"]["episodes"] >= first["counters"]["episodes"]
    assert last["counters"]["wall_time"] > first["counters"]["wall_time"]
    frames = [int(r["frames"]) for r in metrics(run_dir)]
    assert max(frames) == 320 and 192 in frames, proc.stderr[-2000:]
    assert frames == sorted(frames)  # the resumed run appends to the same metrics.csv


def test_resume_from_a_missing_or_corrupt_checkpoint_fails_clearly(tmp_path):
    proc = run_train(f"resume={tmp_path / 'nowhere'}", "logger=csv", *TINY,
                     f"hydra.run.dir={tmp_path / 'run'}", timeout=60)
    assert proc.returncode != 0 and "no such run dir or checkpoint" in proc.stderr
    bad = tmp_path / "bad" / "checkpoints"
    bad.mkdir(parents=True)
    (bad / LAST).write_bytes(b"\x80not a checkpoint at all")
    proc = run_train(f"resume={tmp_path / 'bad' / 'checkpoints' / LAST}", "logger=csv", *TINY,
                     f"hydra.run.dir={tmp_path / 'run2'}", timeout=60)
    assert proc.returncode != 0 and "corrupt" in proc.stderr and "Traceback" not in proc.stderr


# --- checkpoint files, in process -----------------------------------------------------------------
def test_checkpoint_is_written_atomically_and_read_back(tmp_path):
    path = save_checkpoint(tmp_path / "checkpoints" / LAST, {
        "learner": {"w": torch.ones(3)}, "schedules": {}, "counters": {"frames": 7}, "rng": {}})
    assert [p.name for p in path.parent.iterdir()] == [LAST]
    state = load_checkpoint(tmp_path)  # a run dir resolves to checkpoints/last.pt
    assert state["counters"]["frames"] == 7 and torch.equal(state["learner"]["w"], torch.ones(3))


def test_missing_truncated_or_foreign_checkpoints_raise_checkpoint_error(tmp_path):
    with pytest.raises(CheckpointError, match="no such run dir"):
        load_checkpoint(tmp_path / "missing.pt")
    with pytest.raises(CheckpointError, match="no checkpoint found"):
        resolve_checkpoint(tmp_path)
    good = save_checkpoint(tmp_path / "good.pt", {"learner": {"w": torch.zeros(100)},
                                                  "schedules": {}, "counters": {}, "rng": {}})
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(truncated)
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {}}, foreign)
    with pytest.raises(CheckpointError, match="not a buv training checkpoint"):
        load_checkpoint(foreign)
    unsafe = tmp_path / "unsafe.pt"
    torch.save({"format": "buv-train-checkpoint", "obj": argparse.Namespace(x=1)}, unsafe)
    with pytest.raises(CheckpointError, match="corrupt or unreadable"):
        load_checkpoint(unsafe)  # weights_only=True refuses arbitrary objects


@pytest.mark.parametrize("total_frames,init_frames", [(200, 40), (256, 64), (96, 0)])
def test_total_updates_is_what_a_run_makes_and_a_schedule_ends_at_lr_final(tmp_path, total_frames,
                                                                           init_frames):
    from buv.config import load_config
    from buv.train import train

    cfg = load_config({
        "num_envs": 4, "total_frames": total_frames, "algo": {"batch_size": 16,
                                                              "lr_schedule": "linear",
                                                              "lr_final": 0.25},
        "collector": {"frames_per_batch": 32, "init_frames": init_frames, "utd_ratio": 0.1},
        "replay": {"size": 512}, "eval": {"enabled": False},
        "logger": {"backend": "none", "progress_bar": False}, "env": {"task": {"max_steps": 20}}})
    train(cfg, tmp_path / "run")
    learner = load_checkpoint(tmp_path / "run")["learner"]
    assert learner["num_updates"] == cfg.total_updates > 0
    for term, lr in (("actor", cfg.algo.actor_lr), ("critic", cfg.algo.critic_lr)):
        assert learner["optimizers"][term]["param_groups"][0]["lr"] == pytest.approx(lr * 0.25)
