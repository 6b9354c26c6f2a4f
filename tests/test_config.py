"""The typed training config: Hydra composition of buv/conf/, the schema's checks, the presets."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from conftest import composed
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf import OmegaConf

import buv.conf
from buv.algorithms import ALGORITHMS, DEFAULT
from buv.config import ConfigError, TrainConfig, load_config, to_container
from buv.sim.params import SimConfig

CONF = Path(buv.conf.__file__).parent  # the YAML shipped inside the package

GROUPS = {
    "algo": list(ALGORITHMS),  # one YAML per registry entry
    "supervision": ["pid", "none", "pid_per_step"],
    "replay": ["prioritized", "uniform"],
    "exploration": ["decay", "none"],
    "target_update": ["periodic", "soft", "asynchronous"],
    "task": ["static", "line", "random_walk", "mixture"],
    "disturbance": ["none", "state", "control", "push", "mixed"],
    "logger": ["wandb", "csv", "tensorboard", "none"],
    "sim": ["default"],
    "experiment": ["method1", "method2", "method3", "method4", "method5", "paper",
                   "table2", "fig7", "table3", "section7", "robust", "residual"],
}


def test_every_group_has_exactly_the_documented_options():
    for group, options in GROUPS.items():
        found = sorted(p.stem for p in (CONF / group).glob("*.yaml"))
        assert found == sorted(options), group


def test_sim_default_yaml_equals_simconfig_defaults():
    text = (CONF / "sim" / "default.yaml").read_text()
    assert text.startswith("# @package env.sim")
    assert yaml.safe_load(text) == OmegaConf.to_container(OmegaConf.structured(SimConfig()))


def test_default_config_is_ddpg_pid_prioritized_periodic_static():
    cfg = composed()
    assert cfg.algo.name == "ddpg"
    assert cfg.supervision.enabled and cfg.init_policy == "pid" and cfg.needs_pid
    assert cfg.replay.kind == "prioritized"
    assert cfg.exploration.kind == "decay"
    assert cfg.target_update.kind == "periodic"
    assert cfg.env.task.target.kind == "static"
    assert cfg.logger.backend == "wandb" and cfg.logger.mode == "offline"
    assert cfg.num_threads == 1 and cfg.device == "cpu"
    assert all(not d.enabled for d in (cfg.env.disturbance.state, cfg.env.disturbance.control,
                                       cfg.env.disturbance.push))
    assert cfg.env.sim == SimConfig()


@pytest.mark.parametrize("group,option", [(g, o) for g, opts in GROUPS.items() for o in opts])
def test_every_group_option_composes_into_a_valid_config(group, option):
    cfg = composed(f"{group}={option}")
    assert isinstance(cfg, TrainConfig)


def test_env_groups_land_in_the_env_sections():
    cfg = composed("task=random_walk", "disturbance=push")
    assert cfg.env.task.target.kind == "random_walk"
    assert cfg.env.disturbance.push.enabled and not cfg.env.disturbance.state.enabled
    cfg = composed("disturbance=state")
    assert cfg.env.disturbance.state.enabled and cfg.env.disturbance.state.std_mm == 50.0


def test_supervision_none_warms_up_with_random_actions_and_needs_no_pid():
    cfg = composed("supervision=none")
    assert not cfg.supervision.enabled and cfg.init_policy == "random" and not cfg.needs_pid
    cfg = composed("supervision=none", "collector.init_policy=pid")
    assert cfg.needs_pid


def test_make_train_is_the_dataclass_defaults_and_one_overlay():
    """buv/conf/config.yaml picks the groups and adds one value of its own, make train's 3-step
    returns: otherwise the default run is exactly the schema's defaults (load_config without
    Hydra), so each default lives in one place."""
    default = composed()
    assert default.replay.n_steps == 3 and load_config({}).replay.n_steps == 1
    assert to_container(default) == to_container(load_config({"replay": {"n_steps": 3}}))
    assert default.algo.gamma == 0.98 and default.env.reward.lost_penalty == -50.0


def test_paper_preset_has_the_papers_training_settings():
    cfg = composed("experiment=paper")
    assert cfg.total_frames == 2000 * 600 and cfg.env.task.max_steps == 600
    assert cfg.replay.size == 10_000 and cfg.algo.batch_size == 32
    assert cfg.algo.actor_lr == cfg.algo.critic_lr == 1e-3 and cfg.algo.gamma == 0.9
    assert cfg.supervision.decay == cfg.exploration.decay == 0.999
    assert cfg.supervision.floor == cfg.exploration.floor == 0.01
    assert cfg.updates_per_batch == cfg.collector.frames_per_batch  # one update per step
    # Algorithm 1: the update is inside the step loop (a batch of one step of one vehicle), and
    # t of eqs. 18 and 20 counts those training steps
    assert cfg.num_envs == 1 and cfg.collector.frames_per_batch == 1
    assert cfg.supervision.unit == cfg.exploration.unit == "frames"


def test_method3_makes_the_target_updates_asynchronous():
    # eq. 19 "FQ < FA": the target actor lags the critic's target tenfold, the critic's target
    # keeps method 1's soft-update time constant (1/tau updates)
    m3, m1 = composed("experiment=method3").target_update, composed("experiment=method1").target_update
    assert m3.kind == "periodic" and m1.kind == "soft"
    assert m3.fa / m3.tau == 10 * (m3.fq / m3.tau) and m3.fq / m3.tau == 1 / m1.tau


@pytest.mark.parametrize("method,per,noise,periodic,supervised", [
    ("method1", False, False, False, False),
    ("method2", True, True, False, False),
    ("method3", False, False, True, False),
    ("method4", True, True, True, True),
    ("method5", True, False, True, True),
])
def test_table1_methods_switch_the_four_tricks(method, per, noise, periodic, supervised):
    cfg = composed(f"experiment={method}")
    assert cfg.algo.name == "ddpg"
    assert (cfg.replay.kind == "prioritized") is per
    assert (cfg.exploration.kind == "decay") is noise
    assert (cfg.target_update.kind == "periodic") is periodic
    assert cfg.supervision.enabled is supervised


def test_command_line_overrides_beat_the_preset():
    cfg = composed("experiment=paper", "algo.batch_size=64", "num_envs=2",
                   "collector.frames_per_batch=600")
    assert cfg.algo.batch_size == 64 and cfg.num_envs == 2


# --- errors name the key, before anything is built ------------------------------------------------
@pytest.mark.parametrize("override,key", [
    ("algo.name=foo", "algo.name"),
    ("algo.actor_lr=-0.001", "algo.actor_lr"),
    ("algo.critic_lr=0", "algo.critic_lr"),
    ("algo.gamma=1.5", "algo.gamma"),
    ("target_update.tau=0", "target_update.tau"),
    ("target_update.fa=0", "target_update.fa"),
    ("replay.size=0", "replay.size"),
    ("replay.n_steps=0", "replay.n_steps"),
    ("supervision.pro0=2", "supervision.pro0"),
    ("exploration.c0=-1", "exploration.c0"),
    ("pid.p_r=-4", "pid.p_r"),
    ("env.task.max_steps=0", "env.task.max_steps"),
    ("env.sim.control_dt=0.07", "env.sim.control_dt"),
    ("num_envs=0", "num_envs"),
    ("total_frames=-5", "total_frames"),
    ("collector.frames_per_batch=100", "collector.frames_per_batch"),  # not a multiple of 16
    ("collector.init_policy=expert", "collector.init_policy"),
    ("collector.utd_ratio=0", "collector.utd_ratio"),
    ("logger.backend=mlflow", "logger.backend"),
    ("logger.mode=sometimes", "logger.mode"),
    ("device=gpu", "device"),
    ("eval.hold_min=1.5", "eval.hold_min"),
    ("eval.selection=success", "eval.selection"),
])
def test_bad_value_fails_with_a_message_naming_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        composed(override)
    assert str(err.value).startswith(key + "="), str(err.value)


@pytest.mark.parametrize("override,key", [
    ("algo.actor_lr=fast", "algo.actor_lr"),
    ("num_envs=1.5", "num_envs"),
    ("algo.no_such_key=1", "algo.no_such_key"),
    ("env.task.max_steps=many", "env.task.max_steps"),
])
def test_wrong_type_or_unknown_key_fails_while_composing_naming_the_key(override, key):
    with pytest.raises(ConfigCompositionException) as err:
        composed(override)
    assert key in f"{err.value} {err.value.__cause__}"


def test_unknown_algorithm_group_option_lists_the_available_ones():
    with pytest.raises(MissingConfigException) as err:
        composed("algo=ppo")
    assert all(name in str(err.value) for name in ALGORITHMS)


def _foreign_key(name: str) -> str:
    """A key of another algorithm's config that ``name``'s config does not have."""
    own = set(OmegaConf.structured(ALGORITHMS[name].config).keys())
    for other in ALGORITHMS.values():
        extra = set(OmegaConf.structured(other.config).keys()) - own
        if extra:
            return sorted(extra)[0]
    raise AssertionError("every algorithm has the same keys")


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_each_algo_option_is_typed_by_its_own_dataclass(name):
    cfg = composed(f"algo={name}")
    assert type(cfg.algo) is ALGORITHMS[name].config and cfg.algo.name == name
    assert cfg.algo.gamma == 0.98  # the tuned default run's gamma survives each option's schema
    assert composed(f"algo={name}", "experiment=paper").algo.gamma == 0.9
    key = _foreign_key(name)
    with pytest.raises(ConfigCompositionException) as err:
        composed(f"algo={name}", f"algo.{key}=1")
    assert f"algo.{key}" in f"{err.value} {err.value.__cause__}"
    with pytest.raises(ConfigError, match=f"algo.{key}"):
        load_config({"algo": {"name": name, key: 1}})


def test_algo_name_must_match_the_algo_option_and_be_registered():
    other = next(n for n in ALGORITHMS if n != DEFAULT)
    with pytest.raises(ConfigError, match=rf"algo.name='{other}'.*algo={other}"):
        composed(f"algo.name={other}")
    with pytest.raises(ConfigError, match=r"algo.name='ppo'.*must be one of"):
        load_config({"algo": {"name": "ppo"}})


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_load_config_works_without_hydra_and_checks_the_same_things(name):
    cfg = load_config({"algo": {"name": name}, "total_frames": 5000, "env": {"task": {"max_steps": 50}}})
    assert cfg.algo.name == name and cfg.env.task.max_steps == 50
    assert type(cfg.algo) is ALGORITHMS[name].config
    assert load_config(None) == TrainConfig()
    assert load_config(cfg) == cfg
    with pytest.raises(ConfigError, match="algo.actor_lr"):
        load_config({"algo": {"actor_lr": "x"}})
    with pytest.raises(ConfigError, match="nope"):
        load_config({"nope": 1})
    assert to_container(cfg)["algo"]["name"] == name
    assert load_config(to_container(cfg)) == cfg  # a saved config reloads as the same dataclass
