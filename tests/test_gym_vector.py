"""``gymnasium.make_vec("buv/Tracking-v0", vectorization_mode="vector_entry_point")``: the batched
plant behind gymnasium's VectorEnv API, with NEXT_STEP autoreset, accepted by gymnasium's vector
wrappers, and the same numbers as the TorchRL env it wraps."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch

import buv
from buv.envs.gym_vector import BUVTrackingVectorEnv

SPIN = np.array([[1, -1], [-1, 1], [0, 0], [0, 0]], dtype=np.float32)  # 0, 1 lose the target


def make(n: int = 4, **overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. gymnasium's missing-autoreset-mode warning
        return gym.make_vec("buv/Tracking-v0", num_envs=n, vectorization_mode="vector_entry_point",
                            **overrides)


def test_make_vec_returns_the_batched_plant_with_next_step_autoreset():
    env = make(8)
    assert isinstance(env, BUVTrackingVectorEnv) and env.num_envs == 8
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=0)
    assert obs.shape == (8, 6) and obs.dtype == np.float32 and obs in env.observation_space
    assert info["vehicle_pose"].shape == (8, 3) and info["_vehicle_pose"].all()
    obs, reward, term, trunc, info = env.step(env.action_space.sample())
    assert obs in env.observation_space
    assert reward.shape == term.shape == trunc.shape == (8,)
    assert (reward.dtype, term.dtype, trunc.dtype) == (np.float64, np.bool_, np.bool_)


def test_an_ended_vehicle_restarts_on_the_next_step_alone_with_reward_zero():
    env = make(4, task={"lost_time": 0.0, "max_steps": 100})
    env.reset(seed=0)
    ended = before = None
    for _ in range(60):
        obs, reward, term, trunc, _ = env.step(SPIN)
        steps = env.unwrapped._td.get("step_count").squeeze(-1).numpy()
        if ended is not None:
            assert (reward[ended] == 0).all() and not (term[ended] | trunc[ended]).any()
            assert (steps[ended] == 0).all()  # a new episode: the action was not executed
            assert (steps[~ended] == before[~ended] + 1).all()  # the others went on
            return
        if (term | trunc).any():
            assert not (term | trunc)[2:].any()  # only the spinning vehicles lose the target
            ended, before = term | trunc, steps
    pytest.fail("no vehicle lost the target")


def test_truncation_at_max_steps_then_a_new_episode_for_all():
    env = make(3, task={"max_steps": 3})
    first, _ = env.reset(seed=1)
    for _ in range(2):
        assert not env.step(np.zeros((3, 2), np.float32))[3].any()
    _, _, term, trunc, _ = env.step(np.zeros((3, 2), np.float32))
    assert trunc.all() and not term.any()
    obs, reward, term, trunc, _ = env.step(np.ones((3, 2), np.float32))
    assert (reward == 0).all() and not (term | trunc).any()
    assert not np.allclose(obs, first)  # new random starts, not the old episode's


def test_gymnasium_vector_wrappers_count_episodes_through_the_autoreset():
    env = gym.wrappers.vector.RecordEpisodeStatistics(make(4, task={"max_steps": 5}))
    env.reset(seed=0)
    lengths = []
    for _ in range(11):
        _, _, _, _, info = env.step(env.action_space.sample())
        if "episode" in info:
            lengths += info["episode"]["l"][info["_episode"]].tolist()
    assert lengths == [5] * 8  # two whole episodes per vehicle, the reset steps not counted


def test_same_numbers_as_the_torchrl_env_it_wraps():
    env = make(5)
    obs, _ = env.reset(seed=3)
    ref = buv.make_env(5)
    ref.set_seed(3)
    td = ref.reset()
    np.testing.assert_array_equal(obs, td["observation"].numpy())
    actions = np.random.default_rng(0).uniform(-1, 1, (10, 5, 2)).astype(np.float32)
    for a in actions:
        obs, reward, *_ = env.step(a)
        td = ref.step(td.set("action", torch.as_tensor(a)))
        np.testing.assert_array_equal(obs, td["next", "observation"].numpy())
        np.testing.assert_array_equal(reward, td["next", "reward"].squeeze(-1).double().numpy())
        td = td["next"]


def test_bad_seed_and_step_before_reset_are_errors():
    env = make(2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 2), np.float32))
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[0, 1])


def test_bench_prints_the_batched_plant_beside_sync_vector_env(capsys):
    from buv.bench import main

    assert main(["gym-vector", "--num-envs", "2", "--steps", "3"]) == 0
    rows = [line.split("|")[1:-1] for line in capsys.readouterr().out.splitlines()
            if line.startswith("| gymnasium")]
    assert [r[0].strip() for r in rows] == ["gymnasium SyncVectorEnv",
                                            "gymnasium make_vec vector_entry_point"]
    assert float(rows[0][4]) == 1.0 and all(float(r[3].replace(",", "")) > 0 for r in rows)


def test_cleanrl_style_ppo_example_trains_on_the_vector_env(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "cleanrl_ppo_vector.py"
    spec = importlib.util.spec_from_file_location("cleanrl_ppo_vector", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    out = example.main(["--num-envs", "4", "--num-steps", "8", "--total-timesteps", "64",
                        "--update-epochs", "1", "--save", str(tmp_path / "actor.pt")])
    assert out["iterations"] == 2
    actor = torch.load(tmp_path / "actor.pt", weights_only=True)
    assert actor["4.weight"].shape == (2, 64)  # the mean head: two fin frequencies
