"""Config validation: every bad value fails with a ValueError naming the key and its range."""

import pytest
import torch
from omegaconf import OmegaConf

from buv.algorithms import ALGORITHMS, DEFAULT, EntropyConfig, TargetUpdateConfig, get_algorithm
from buv.models import ModelConfig
from buv.policy import ExplorationConfig, SupervisionConfig
from buv.replay import ReplayConfig

torch.set_num_threads(1)


ALGOS = list(ALGORITHMS)
LEARNING_RATES = [(n, key) for n, a in ALGORITHMS.items()
                  for key in ("actor_lr", "critic_lr", "alpha_lr")
                  if key in a.config.__dataclass_fields__]


@pytest.mark.parametrize("algo", ALGOS)
def test_defaults_are_valid_and_match_the_fast_configuration(algo):
    a, t = get_algorithm(algo).config(), TargetUpdateConfig()
    get_algorithm(algo).check(a)
    t.validate()
    assert (a.name, a.gamma, a.actor_lr, a.critic_lr, a.batch_size) == (algo, 0.98, 1e-3, 1e-3,
                                                                         128)
    assert (t.tau, t.fq, t.fa) == (0.005, 1, 2) and t.fq < t.fa  # eq. 19: FQ < FA


def test_the_registry_lists_the_default_first_and_each_entry_under_its_own_name():
    assert next(iter(ALGORITHMS)) == DEFAULT
    for name, entry in ALGORITHMS.items():
        assert entry.name == name == entry.config().name
        assert entry.policy_delay(entry.config()) >= 1


def test_unknown_algorithm_names_the_key_and_lists_the_allowed_ones():
    with pytest.raises(ValueError, match=r"algo\.name='ppo'.*must be one of") as err:
        get_algorithm("ppo")
    assert all(repr(name) in str(err.value) for name in ALGORITHMS)


@pytest.mark.parametrize("algo, key", LEARNING_RATES)
@pytest.mark.parametrize("value", [-1e-3, 0.0, float("nan")])
def test_non_positive_learning_rate_is_rejected(algo, key, value):
    with pytest.raises(ValueError, match=rf"algo\.{key}=.*> 0"):
        get_algorithm(algo).config(**{key: value}).validate()


def test_every_entropy_algorithm_has_a_temperature_learning_rate():
    assert [n for n, key in LEARNING_RATES if key == "alpha_lr"] == [
        n for n, a in ALGORITHMS.items() if issubclass(a.config, EntropyConfig)]


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("gamma", [0.0, 1.5, -0.1])
def test_discount_outside_unit_interval_is_rejected(algo, gamma):
    with pytest.raises(ValueError, match=r"algo\.gamma=.*\(0, 1\]"):
        get_algorithm(algo).config(gamma=gamma).validate()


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
        get_algorithm(DEFAULT).config(loss_function="huber").validate()


@pytest.mark.parametrize("algo", ALGOS)
def test_grad_clip_and_ensemble_size_are_checked(algo):
    config = get_algorithm(algo).config
    with pytest.raises(ValueError, match=r"algo\.max_grad_norm"):
        config(max_grad_norm=-1.0).validate()
    config(max_grad_norm=1.0).validate()
    if "num_qvalue_nets" in config.__dataclass_fields__:
        with pytest.raises(ValueError, match=r"algo\.num_qvalue_nets"):
            config(num_qvalue_nets=0).validate()


def test_td3_policy_delay_and_redq_subset_are_checked():
    with pytest.raises(ValueError, match=r"algo\.policy_delay"):
        get_algorithm("td3").config(policy_delay=0).validate()
    assert get_algorithm("td3").policy_delay(get_algorithm("td3").config(policy_delay=3)) == 3
    with pytest.raises(ValueError, match=r"algo\.sub_sample_len=11.*an integer in \[1, 10\]"):
        get_algorithm("redq").config(sub_sample_len=11).validate()


def test_replay_config_rejects_bad_kind_and_beta():
    with pytest.raises(ValueError, match=r"replay\.kind"):
        ReplayConfig(kind="her").validate()
    with pytest.raises(ValueError, match=r"replay\.beta"):
        ReplayConfig(beta=1.5).validate()


@pytest.mark.parametrize("schema", [*(a.config for a in ALGORITHMS.values()), TargetUpdateConfig,
                                    ReplayConfig, ModelConfig, ExplorationConfig,
                                    SupervisionConfig])
def test_configs_are_omegaconf_structured_schemas(schema):
    merged = OmegaConf.merge(OmegaConf.structured(schema), {})
    obj = OmegaConf.to_object(merged)
    assert isinstance(obj, schema)
    obj.validate()
