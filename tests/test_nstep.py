"""n-step transitions (``replay.n_steps``): ``NStepReturns`` against a per-step reference on random
episode boundaries, every algorithm's TD target discounting by ``gamma^m``, and a training run that
stores them."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

import buv
import buv.training.loop
from buv.algorithms import ALGORITHMS, Learner, TargetUpdateConfig, get_algorithm
from buv.config import ConfigError, load_config
from buv.replay import STEPS_KEY, NStepReturns, make_n_step

torch.set_num_threads(1)


def _batch(num_envs: int, steps: int, gen: torch.Generator) -> TensorDict:
    """A collector-shaped batch [num_envs, T]: observation t, next observation t + 1 (scaled so the
    two are told apart), random rewards, random terminal and time-limit ends."""
    t = torch.arange(steps, dtype=torch.float32).expand(num_envs, steps)[..., None]
    terminated = torch.rand(num_envs, steps, 1, generator=gen) < 0.15
    truncated = ~terminated & (torch.rand(num_envs, steps, 1, generator=gen) < 0.1)
    return TensorDict({
        "observation": t.clone(),
        "next": {"observation": 100 + t, "reward": torch.randn(num_envs, steps, 1, generator=gen),
                 "terminated": terminated, "truncated": truncated,
                 "done": terminated | truncated},
    }, batch_size=[num_envs, steps])


def _reference(td: TensorDict, gamma: float, n: int, i: int, t: int):
    """Step by step: (summed reward, m, next observation, terminated, truncated) of transition t."""
    nxt, total, steps = td["next"], 0.0, td.shape[-1]
    for k in range(n):
        total += gamma**k * float(nxt["reward"][i, t + k])
        if bool(nxt["done"][i, t + k]) or k == n - 1 or t + k == steps - 1:
            last = t + k
            return (total, k + 1, float(nxt["observation"][i, last]),
                    bool(nxt["terminated"][i, last]), bool(nxt["truncated"][i, last]))
    raise AssertionError("unreachable")


@pytest.mark.parametrize("n", [2, 3, 5])
@pytest.mark.parametrize("seed", range(4))
def test_n_step_transitions_match_a_step_by_step_reference(n, seed):
    gen = torch.Generator().manual_seed(seed)
    gamma = 0.9
    td = _batch(3, 17, gen)
    out = NStepReturns(gamma=gamma, n_steps=n)(td.clone())
    steps = out[STEPS_KEY].squeeze(-1)
    for i in range(td.shape[0]):
        for t in range(td.shape[1]):
            reward, m, obs, terminated, truncated = _reference(td, gamma, n, i, t)
            assert float(out["next", "reward"][i, t]) == pytest.approx(reward, abs=1e-5)
            assert int(steps[i, t]) == m
            assert float(out["next", "observation"][i, t]) == obs
            # a window that ends on a terminal step does not bootstrap (torchrl's MultiStep alone
            # would keep step t's terminated=False there)
            assert bool(out["next", "terminated"][i, t]) == terminated
            assert bool(out["next", "truncated"][i, t]) == truncated
            assert bool(out["next", "done"][i, t]) == (terminated or truncated)
    assert torch.equal(out["observation"], td["observation"])  # s_t and a_t stay those of step t
    assert torch.equal(out["next", "original_reward"], td["next", "reward"])


def test_one_step_is_no_transform_and_n_steps_is_validated():
    assert make_n_step(1, 0.98) is None
    assert isinstance(make_n_step(3, 0.98), NStepReturns)
    with pytest.raises(ConfigError, match=r"^replay\.n_steps=0"):
        load_config({"replay": {"n_steps": 0}})


@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_every_algorithm_discounts_the_bootstrap_by_gamma_to_the_m(algo, monkeypatch):
    """The loss's TD(0) target is r + gamma^m (1 - terminated) V(s'), with m read from the batch."""
    env = buv.make_env(4, seed=0)
    torch.manual_seed(0)
    batch = env.rollout(8, break_when_any_done=False).reshape(-1)
    batch["next", "terminated"] = torch.zeros_like(batch["next", "terminated"])
    batch["next", "done"] = torch.zeros_like(batch["next", "done"])
    entry = get_algorithm(algo)
    cfg = entry.config(gamma=0.9)
    learner = Learner(cfg, TargetUpdateConfig(), entry.make_actor(action_spec=env.action_spec),
                      entry.make_critic(), env.action_spec)
    estimator = learner.loss_module.value_estimator
    targets = []
    original = estimator.value_estimate

    def recording(*args, **kwargs):
        targets.append(original(*args, **kwargs).detach().clone())
        return targets[-1]

    monkeypatch.setattr(estimator, "value_estimate", recording)
    reward = batch["next", "reward"]
    for m in (1, 3):
        sample = batch.clone()
        sample[STEPS_KEY] = torch.full((sample.shape[0], 1), m)  # what the buffer stores
        torch.manual_seed(1)  # the same target noise / sampled actions for both
        entry.compute_terms(learner.loss_module, sample, True)
    assert len(targets) >= 2
    one, three = targets[0], targets[len(targets) // 2]
    torch.testing.assert_close(three - reward, 0.9**2 * (one - reward), rtol=1e-4, atol=1e-5)


def test_training_with_n_steps_stores_n_step_transitions(tmp_path, monkeypatch):
    buffers = []
    make = buv.training.loop.make_replay_buffer
    monkeypatch.setattr(buv.training.loop, "make_replay_buffer",
                        lambda *a, **k: buffers.append(make(*a, **k)) or buffers[-1])
    cfg = load_config({
        "num_envs": 4, "total_frames": 256, "replay": {"n_steps": 3, "size": 512},
        "algo": {"batch_size": 16},
        "collector": {"frames_per_batch": 64, "init_frames": 64, "utd_ratio": 0.0625},
        "eval": {"interval_frames": 256, "pid_baseline": False},
        "logger": {"backend": "none", "progress_bar": False}, "checkpoint": {"enabled": False},
        "env": {"task": {"max_steps": 10}}})
    buv.training.loop.train(cfg, tmp_path / "run")
    stored = buffers[0][:]
    assert len(buffers[0]) == 256
    steps = stored[STEPS_KEY].flatten()
    assert set(steps.tolist()) == {1, 2, 3}  # 3 inside an episode, fewer at its end / a batch's end
    assert "original_reward" not in stored["next"].keys()  # only what the losses read is stored
    assert torch.isfinite(stored["next", "reward"]).all()
