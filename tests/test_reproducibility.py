"""One seed, one run: the same seed gives a byte-identical metrics.csv (wall-clock columns, named
*time* / *fps*, aside) for every algorithm, prioritized and uniform replay, with and without
supervision, all disturbances on; another seed gives another run. Through the real CLI too."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from conftest import TINY, metrics_rows, ok, run_train, wall_clock

import buv.algorithms
from buv.config import load_config
from buv.envs.gym_env import BUVTrackingGymEnv
from buv.train import train

DISTURBED = {"state": {"enabled": True, "prob": 0.3}, "control": {"enabled": True, "prob": 0.3},
             "push": {"enabled": True, "prob": 0.3}}


def tiny(algo: str, replay: str, supervised: bool, seed: int = 0):
    return load_config({
        "seed": seed, "num_envs": 4, "total_frames": 128,
        "algo": {"name": algo, "batch_size": 16},
        "collector": {"frames_per_batch": 32, "init_frames": 32, "utd_ratio": 0.125},
        "replay": {"kind": replay, "size": 512}, "supervision": {"enabled": supervised},
        "eval": {"interval_frames": 64, "pid_baseline": False},
        "logger": {"backend": "none", "interval_frames": 32, "progress_bar": False},
        "checkpoint": {"enabled": False},
        "env": {"task": {"max_steps": 20}, "disturbance": DISTURBED}})


# Every algorithm with each replay kind and each supervision state (pairwise: prioritized with
# the PID, uniform without), and every cross of replay and supervision for DDPG: the replay's and
# the supervisor's random streams are the run's, not the algorithm's. One case per test, so that
# the workers share them out.
SAME_SEED_CASES = [(algo, replay, supervised) for algo in buv.algorithms.ALGORITHMS
                   for replay, supervised in (("prioritized", True), ("uniform", False))]
SAME_SEED_CASES += [("ddpg", "prioritized", False), ("ddpg", "uniform", True)]


@pytest.mark.parametrize(("algo", "replay", "supervised"), SAME_SEED_CASES)
def test_same_seed_gives_identical_metrics(tmp_path, algo, replay, supervised):
    runs = []
    for i in range(2):
        run_dir = tmp_path / str(i)
        train(tiny(algo, replay, supervised), run_dir)
        runs.append(metrics_rows(run_dir))
    assert runs[0] == runs[1]
    assert any(r.get("loss/loss_critic") for r in runs[0])  # updates ran


def test_different_seeds_give_different_runs(tmp_path):
    train(tiny("ddpg", "prioritized", True, seed=0), tmp_path / "s0")
    train(tiny("ddpg", "prioritized", True, seed=1), tmp_path / "s1")
    assert metrics_rows(tmp_path / "s0") != metrics_rows(tmp_path / "s1")


def test_wall_clock_columns_are_named_so(tmp_path):
    train(tiny("td3", "uniform", False), tmp_path / "run")
    with (tmp_path / "run" / "metrics.csv").open() as f:
        header = next(csv.reader(f))
    assert {"perf/fps", "perf/updates_fps", "perf/wall_time"} <= set(header)
    assert not [c for c in header if c.startswith("perf/") and not wall_clock(c)
                and c not in ("perf/updates", "perf/episodes")]


def test_cli_same_seed_runs_are_identical(tmp_path):
    """``python -m buv.train total_frames=... logger=csv`` twice (prioritized replay, PID
    supervision, pushes on): the two metrics.csv agree in every non-wall-clock column."""
    args = ["logger=csv", *TINY, "disturbance=push", "env.disturbance.push.prob=0.3"]
    for name in ("a", "b"):
        ok(run_train(*args, f"hydra.run.dir={tmp_path / name}"))
    assert metrics_rows(tmp_path / "a") == metrics_rows(tmp_path / "b")


def test_gym_reset_with_a_seed_replays_the_episode_with_disturbances():
    env = BUVTrackingGymEnv(disturbance=DISTURBED)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(25, 2)).astype(np.float32)

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, reward, *_ = env.step(a)
            out.append(np.append(obs, reward))
        return np.concatenate(out)

    first = episode(3)
    episode(4)  # something else in between
    assert np.array_equal(episode(3), first)
    assert not np.array_equal(episode(4), first)
    torch.manual_seed(123)  # torch's global generator plays no part
    assert np.array_equal(episode(3), first)


def test_prioritized_replay_samples_from_its_generator_not_numpy():
    """TorchRL's PrioritizedSampler reads numpy's global RNG on CPU unless given a generator;
    with one (as the loop passes) numpy's state neither matters nor moves."""
    from tensordict import TensorDict

    from buv.replay import ReplayConfig, make_replay_buffer
    from buv.seeding import RunSeeds

    def draws(numpy_seed):
        rb = make_replay_buffer(ReplayConfig(size=64), 8,
                                generator=RunSeeds(0).torch_generator("replay"))
        rb.extend(TensorDict({"x": torch.arange(64.0)[:, None]}, [64]))
        np.random.seed(numpy_seed)
        before = np.random.get_state()[1].copy()
        out = torch.cat([rb.sample()["x"] for _ in range(5)])
        assert np.array_equal(np.random.get_state()[1], before)
        return out

    assert torch.equal(draws(1), draws(2))
