"""``buv/Tracking-v0``: gymnasium's checker and agreement with the batched TorchRL env."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import buv


# The state is physically unbounded while the target is lost, so the Box is (-inf, inf).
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
