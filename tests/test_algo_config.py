"""Config validation: every bad value fails with a ValueError naming the key and its range."""

import pytest
import torch
from omegaconf import OmegaConf

from buv.algorithms import ALGORITHMS, AlgoConfig, TargetUpdateConfig
from buv.models import ModelConfig
from buv.policy import ExplorationConfig, SupervisionConfig
from buv.replay import ReplayConfig

torch.set_num_threads(1)


def test_defaults_are_valid_and_match_the_fast_configuration():
    a, t = AlgoConfig(), TargetUpdateConfig()
    a.validate()
    t.validate()
    assert (a.name, a.gamma, a.actor_lr, a.critic_lr, a.batch_size) == ("ddpg", 0.95, 1e-3, 1e-3,
                                                                         128)
    assert (t.tau, t.fq, t.fa) == (0.005, 1, 2) and t.fq < t.fa  # eq. 19: FQ < FA
    assert a.policy_delay == 2


def test_unknown_algorithm_names_the_key_and_lists_the_allowed_ones():
    with pytest.raises(ValueError, match=r"algo\.name='ppo'.*\('ddpg', 'td3', 'sac'\)"):
        AlgoConfig(name="ppo").validate()
    assert ALGORITHMS == ("ddpg", "td3", "sac")


@pytest.mark.parametrize("key", ["actor_lr", "critic_lr", "alpha_lr"])
@pytest.mark.parametrize("value", [-1e-3, 0.0, float("nan")])
def test_non_positive_learning_rate_is_rejected(key, value):
    with pytest.raises(ValueError, match=rf"algo\.{key}=.*> 0"):
        AlgoConfig(**{key: value}).validate()


@pytest.mark.parametrize("gamma", [0.0, 1.5, -0.1])
def test_discount_outside_unit_interval_is_rejected(gamma):
    with pytest.raises(ValueError, match=r"algo\.gamma=.*\(0, 1\]"):
        AlgoConfig(gamma=gamma).validate()


@pytest.mark.parametrize("tau", [0.0, -0.1, 1.5])
def test_tau_outside_unit_interval_is_rejected(tau):
    with pytest.raises(ValueError, match=r"target_update\.tau=.*\(0, 1\]"):
        TargetUpdateConfig(tau=tau).validate()


@pytest.mark.parametrize("key", ["fa", "fq"])
@pytest.mark.parametrize("value", [0, -2, 1.5])
def test_target_periods_below_one_are_rejected(key, value):
    with pytest.raises(ValueError, match=rf"target_update\.{key}=.*integer >= 1"):
        TargetUpdateConfig(**{key: value}).validate()


def test_unknown_target_kind_and_loss_function_are_rejected():
    with pytest.raises(ValueError, match=r"target_update\.kind=.*'periodic', 'soft'"):
        TargetUpdateConfig(kind="hard").validate()
    with pytest.raises(ValueError, match=r"algo\.loss_function"):
        AlgoConfig(loss_function="huber").validate()


def test_td3_policy_delay_and_grad_clip_are_checked():
    with pytest.raises(ValueError, match=r"algo\.policy_delay"):
        AlgoConfig(policy_delay=0).validate()
    with pytest.raises(ValueError, match=r"algo\.max_grad_norm"):
        AlgoConfig(max_grad_norm=-1.0).validate()
    AlgoConfig(max_grad_norm=1.0).validate()


def test_replay_config_rejects_bad_kind_and_beta():
    with pytest.raises(ValueError, match=r"replay\.kind"):
        ReplayConfig(kind="her").validate()
    with pytest.raises(ValueError, match=r"replay\.beta"):
        ReplayConfig(beta=1.5).validate()


@pytest.mark.parametrize("schema", [AlgoConfig, TargetUpdateConfig, ReplayConfig, ModelConfig,
                                    ExplorationConfig, SupervisionConfig])
def test_configs_are_omegaconf_structured_schemas(schema):
    merged = OmegaConf.merge(OmegaConf.structured(schema), {})
    obj = OmegaConf.to_object(merged)
    assert isinstance(obj, schema)
    obj.validate()
