"""Eq. 19: periodic soft updates of the target actor (every FA) and target critic (every FQ)."""

import pytest
import torch
from torchrl.objectives import SoftUpdate

from buv.algorithms import ALGORITHMS, PeriodicSoftUpdate, TargetUpdateConfig, get_algorithm
from buv.algorithms.target_update import make_target_updater

torch.set_num_threads(1)
TAU = 0.05


def _loss(algo: str, seed: int = 0):
    torch.manual_seed(seed)
    entry = get_algorithm(algo)
    actor = entry.make_actor()
    return entry.make_loss(entry.config(), actor, entry.make_critic(),
                           action_spec=actor.spec["action"])


def _targets(loss) -> dict[str, torch.Tensor]:
    out = {}
    for name in ("target_actor_network_params", "target_value_network_params",
                 "target_qvalue_network_params"):
        params = getattr(loss, name, None)
        if params is None:
            continue
        for k, v in params.flatten_keys(".").items():
            out[f"{name}.{k}"] = v.detach().clone()
    return out


def _perturb(loss, seed: int) -> None:
    """Stand-in for an optimizer step: move every trained parameter, reproducibly."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name in ("actor_network_params", "value_network_params", "qvalue_network_params"):
            params = getattr(loss, name, None)
            if params is None:
                continue
            for k in sorted(params.flatten_keys(".").keys()):
                p = params.flatten_keys(".")[k]
                p.add_(torch.randn(p.shape, generator=g) * 0.1)


@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_unit_periods_equal_torchrl_soft_update_parameter_by_parameter(algo):
    ref, ours = _loss(algo), _loss(algo)
    soft = SoftUpdate(ref, tau=TAU)
    periodic = PeriodicSoftUpdate(ours, tau=TAU, actor_period=1, critic_period=1)
    assert _targets(ref).keys() == _targets(ours).keys()
    for step in range(5):
        _perturb(ref, step)
        _perturb(ours, step)
        soft.step()
        periodic.step()
        a, b = _targets(ref), _targets(ours)
        for k in a:
            assert torch.equal(a[k], b[k]), (step, k)


@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_fa4_fq2_updates_each_target_on_its_own_period_only(algo):
    loss = _loss(algo)
    upd = PeriodicSoftUpdate(loss, tau=TAU, actor_period=4, critic_period=2)
    actor_steps, critic_steps = [], []
    for t in range(1, 13):
        _perturb(loss, t)
        before = _targets(loss)
        upd.step()
        after = _targets(loss)
        moved_actor = [not torch.equal(before[k], after[k]) for k in before if "actor" in k]
        moved_critic = [not torch.equal(before[k], after[k]) for k in before if "actor" not in k]
        # a target moves as a whole or not at all: untouched between its periods
        assert all(moved_actor) or not any(moved_actor)
        assert all(moved_critic) or not any(moved_critic)
        if all(moved_actor):
            actor_steps.append(t)
        if all(moved_critic):
            critic_steps.append(t)
    assert actor_steps == [4, 8, 12]  # mod(t, FA) = 0
    assert critic_steps == [2, 4, 6, 8, 10, 12]  # mod(t, FQ) = 0
    assert upd.num_updates == {"actor": 3, "critic": 6}
    assert upd.steps == {"actor": 12, "critic": 12}


def test_soft_update_formula_is_eq19_with_tau():
    loss = _loss("ddpg")
    upd = PeriodicSoftUpdate(loss, tau=TAU, actor_period=1, critic_period=1)
    _perturb(loss, 0)
    src = loss.actor_network_params.flatten_keys(".")
    before = _targets(loss)
    upd.step()
    after = _targets(loss)
    for k, p in src.items():
        key = f"target_actor_network_params.{k}"
        torch.testing.assert_close(after[key], TAU * p.detach() + (1 - TAU) * before[key])


def test_actor_flag_false_leaves_target_actor_counter_and_params_alone():
    loss = _loss("td3")
    upd = PeriodicSoftUpdate(loss, tau=TAU, actor_period=1, critic_period=1)
    _perturb(loss, 0)
    before = _targets(loss)
    upd.step(actor=False)
    after = _targets(loss)
    assert all(torch.equal(before[k], after[k]) for k in before if "actor" in k)
    assert not any(torch.equal(before[k], after[k]) for k in before if "actor" not in k)
    assert upd.steps == {"actor": 0, "critic": 1}


def test_sac_has_only_critic_targets_so_the_actor_rule_is_a_no_op():
    loss = _loss("sac")
    upd = PeriodicSoftUpdate(loss, tau=TAU, actor_period=2, critic_period=1)
    assert upd.groups == {"critic"}
    for _ in range(4):
        upd.step()
    assert upd.num_updates == {"actor": 0, "critic": 4}


def test_state_dict_restores_the_phase_of_each_counter():
    upd = PeriodicSoftUpdate(_loss("ddpg"), tau=TAU, actor_period=4, critic_period=2)
    for _ in range(3):
        upd.step()
    other = PeriodicSoftUpdate(_loss("ddpg"), tau=TAU, actor_period=4, critic_period=2)
    other.load_state_dict(upd.state_dict())
    assert other.steps == {"actor": 3, "critic": 3}
    assert other.num_updates == {"actor": 0, "critic": 1}
    other.step()
    assert other.num_updates == {"actor": 1, "critic": 2}


def test_kind_soft_builds_torchrl_soft_update_and_periodic_builds_eq19():
    assert type(make_target_updater(TargetUpdateConfig(kind="soft"), _loss("ddpg"))) is SoftUpdate
    upd = make_target_updater(TargetUpdateConfig(kind="periodic", fa=3, fq=1), _loss("ddpg"))
    assert isinstance(upd, PeriodicSoftUpdate) and upd.periods == {"actor": 3, "critic": 1}


def test_zero_period_is_rejected():
    with pytest.raises(ValueError, match="actor_period"):
        PeriodicSoftUpdate(_loss("ddpg"), tau=TAU, actor_period=0)


@pytest.mark.parametrize("algo", [n for n, a in ALGORITHMS.items() if a.target_networks])
def test_every_algorithm_with_targets_gets_eq19_critic_targets(algo):
    loss = _loss(algo)
    upd = PeriodicSoftUpdate(loss, tau=TAU, actor_period=2, critic_period=1)
    assert "critic" in upd.groups
    has_target_actor = any(k == "target_actor_network_params" for k, _ in loss.named_children())
    assert ("actor" in upd.groups) == has_target_actor
    _perturb(loss, 0)
    before = _targets(loss)
    upd.step()
    after = _targets(loss)
    assert any(not torch.equal(before[k], after[k]) for k in before if "actor" not in k)
