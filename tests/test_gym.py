"""``buv/Tracking-v0``: gymnasium's checker and agreement with the batched TorchRL env."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import buv


# dx, dy, u, r are physically unbounded (a lost target, sensor noise, pushes): +-inf in the Box.
@pytest.mark.filterwarnings("ignore:.*Box observation space.*:UserWarning")
def test_registered_on_import_and_passes_gymnasium_check_env():
    assert "buv/Tracking-v0" in gym.registry
    env = gym.make("buv/Tracking-v0")
    check_env(env.unwrapped, skip_render_check=True)


def test_gym_env_reproduces_the_torchrl_env_step_for_step():
    genv = gym.make("buv/Tracking-v0", task={"start": {"mode": "fixed"}})
    tenv = buv.make_env(1, seed=5, task={"start": {"mode": "fixed"}})
    obs, _ = genv.reset(seed=5)
    td = tenv.reset()
    np.testing.assert_allclose(obs, td["observation"][0].numpy(), atol=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1, 1, size=2).astype(np.float32)
        obs, reward, term, trunc, info = genv.step(a)
        td = tenv.step(td.set("action", torch.from_numpy(a)[None]))
        nxt = td["next"]
        np.testing.assert_allclose(obs, nxt["observation"][0].numpy(), atol=1e-6)
        assert reward == pytest.approx(nxt["reward"].item(), abs=1e-6)
        assert term == nxt["terminated"].item() and trunc == nxt["truncated"].item()
        td = nxt


def test_step_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        buv.envs.gym_env.BUVTrackingGymEnv().step(np.zeros(2, np.float32))


def test_spec_says_the_horizon_the_env_truncates_at_and_no_second_time_limit():
    env = gym.make("buv/Tracking-v0")
    assert env.spec.max_episode_steps == 200 == env.unwrapped._env.env_config.task.max_steps
    short = gym.make("buv/Tracking-v0", task={"max_steps": 7})
    assert short.spec.max_episode_steps == 7
    wrappers = []
    e = short
    while isinstance(e, gym.Wrapper):
        wrappers.append(type(e).__name__)
        e = e.env
    assert "TimeLimit" not in wrappers  # the env truncates itself, once
    short.reset(seed=0)
    flags = [short.step(np.zeros(2, np.float32))[2:4] for _ in range(7)]
    assert flags[-1] == (False, True) and not any(any(f) for f in flags[:-1])
    # recreated from its spec: gymnasium's TimeLimit comes back at the same step
    assert gym.make(short.spec).spec.max_episode_steps == 7


def test_observation_space_is_bounded_where_the_physics_is_and_holds_every_observation():
    env = gym.make("buv/Tracking-v0", task={"max_steps": 60, "target": {"kind": "random_walk"}},
                   disturbance={"state": {"enabled": True}, "control": {"enabled": True},
                                "push": {"enabled": True}},
                   observation={"history": 2, "previous_action": True})
    space = env.observation_space
    assert space.shape == (16,)
    frame = np.isfinite(space.high[:8])
    assert frame.tolist() == [True, False, False, True, False, False, True, True]
    assert space.low[0] == 0 and space.high[0] == 1 and space.high[6:8].tolist() == [1, 1]
    assert space.high[3] == pytest.approx(np.pi / 0.8)  # the bearing over its scale
    rng = np.random.default_rng(1)
    for episode in range(3):
        obs, _ = env.reset(seed=episode)
        assert space.contains(obs)
        for _ in range(60):
            obs, _, term, trunc, _ = env.step(rng.uniform(-1.5, 1.5, 2).astype(np.float32))
            assert space.contains(obs), obs
            if term or trunc:
                break


def test_vector_env_space_and_spec_follow_the_observation_and_horizon():
    venv = gym.make_vec("buv/Tracking-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        observation={"history": 3}, task={"max_steps": 9})
    assert venv.single_observation_space.shape == (18,)
    assert venv.observation_space.shape == (3, 18)
    assert venv.spec.max_episode_steps == 9
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
