"""``buv.load_policy``: a trained policy from a run dir or a lone ``.pt`` (made by the real train
command), deterministic by default (SAC included), untrusted checkpoints refused."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

import buv
from buv.load import PolicyLoadError, TrainedPolicy


def test_a_lone_pt_rebuilds_the_policy_of_its_run(sac_run, tmp_path):
    lone = tmp_path / "policy.pt"  # no .hydra/ beside it: the config comes from the checkpoint
    shutil.copy(sac_run / "checkpoints" / "last.pt", lone)
    from_pt = buv.load_policy(lone)
    from_run = buv.load_policy(sac_run, name="last")
    assert isinstance(from_pt, TrainedPolicy) and from_pt.config.algo.name == "sac"
    assert from_pt.config.model.actor_hidden == [32, 16]  # a non-default net: not the defaults
    assert from_pt.info["frames"] == 192  # TINY's total_frames
    obs = torch.randn(7, 6)
    a = from_pt(obs)
    assert a.shape == (7, 2) and a.abs().max() <= 1
    assert torch.equal(a, from_run(obs))
    assert buv.load_policy(sac_run).info["checkpoint"].endswith("best.pt")


def test_sac_is_deterministic_by_default_in_any_exploration_context(sac_run):
    policy = buv.load_policy(sac_run)
    obs = torch.randn(64, 6)
    first = policy(obs)
    with set_exploration_type(ExplorationType.RANDOM):
        assert torch.equal(policy(obs), first)
    assert torch.equal(policy(obs), first)
    with set_exploration_type(ExplorationType.DETERMINISTIC):  # = the actor's tanh(loc)
        assert torch.equal(policy.actor(TensorDict(observation=obs, batch_size=[64]))
                           ["action"], first)
    sampling = buv.load_policy(sac_run, deterministic=False)
    assert not torch.equal(sampling(obs), sampling(obs))


def test_the_policy_drives_the_env_it_was_trained_in(sac_run):
    policy = buv.load_policy(sac_run)
    env = buv.make_env(3, cfg=policy.config.env, seed=0)
    td = env.rollout(5, policy)
    assert td["action"].shape == (3, 5, 2)


def test_bad_checkpoints_are_clear_errors(sac_run, tmp_path):
    with pytest.raises(PolicyLoadError, match="no such run dir or checkpoint file"):
        buv.load_policy(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(PolicyLoadError, match="no checkpoint found"):
        buv.load_policy(tmp_path / "empty")
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(PolicyLoadError, match="corrupt or unreadable"):
        buv.load_policy(garbage)
    # a pickle that would run code on load is refused (weights_only=True)
    evil = tmp_path / "evil.pt"
    torch.save({"format": "buv-train-checkpoint", "version": 1, "payload": _Evil()}, evil)
    with pytest.raises(PolicyLoadError, match="corrupt or unreadable"):
        buv.load_policy(evil)
    # a checkpoint without a config and no run dir beside it
    state = torch.load(sac_run / "checkpoints" / "last.pt", weights_only=True)
    del state["config"]
    torch.save(state, tmp_path / "old.pt")
    with pytest.raises(PolicyLoadError, match="holds no config"):
        buv.load_policy(tmp_path / "old.pt")


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_predict_returns_the_kind_and_shape_it_was_given(sac_run):
    policy = buv.load_policy(sac_run)
    size = policy.config.env.observation.size
    obs = np.random.default_rng(0).normal(size=(5, size))  # float64: cast to float32
    batch = policy.predict(obs)
    assert isinstance(batch, np.ndarray) and batch.shape == (5, 2) and batch.dtype == np.float32
    one = policy.predict(obs[0])
    assert one.shape == (2,) and np.allclose(one, batch[0], atol=1e-6)
    assert np.allclose(policy.predict(obs[0].tolist()), one, atol=1e-6)
    t = policy.predict(torch.as_tensor(obs, dtype=torch.float32))
    assert isinstance(t, torch.Tensor) and t.shape == (5, 2)
    assert np.allclose(t.numpy(), batch, atol=1e-6)
    assert np.array_equal(policy.predict(obs), batch)  # deterministic by default
    assert not np.array_equal(policy.predict(obs, deterministic=False),
                              policy.predict(obs, deterministic=False))  # SAC samples
    for bad in (np.zeros(size + 1), np.zeros((2, 3, size))):
        with pytest.raises(ValueError, match=rf"one observation \[{size}\] or a batch"):
            policy.predict(bad)


def test_the_policy_acts_without_gradients(sac_run):
    policy = buv.load_policy(sac_run)
    obs = np.zeros(policy.config.env.observation.size, np.float32)
    action = policy(torch.as_tensor(obs))
    assert not action.requires_grad
    assert action.numpy().shape == (2,)  # no "Can't call numpy() on Tensor that requires grad"
    td = policy(TensorDict(observation=torch.zeros(3, obs.size), batch_size=[3]))
    assert not td["action"].requires_grad
