"""The paper-experiment presets of ``buv/conf/experiment/`` (table2, fig7, table3, section7): each
composes through Hydra's compose API, sets what its experiment needs, and the sweeps carry their
grid in ``hydra.sweeper.params``. Composition only, no training."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

import buv.conf
from buv.config import TrainConfig, load_config

CONF = Path(buv.conf.__file__).parent  # the YAML shipped inside the package
METHODS = {  # Table I: (prioritized replay, exploration noise, periodic targets, supervision)
    "method1": (False, False, False, False),
    "method2": (True, True, False, False),
    "method3": (False, False, True, False),
    "method4": (True, True, True, True),
    "method5": (True, False, True, True),
}


def _compose(*overrides: str, hydra: bool = False):
    with initialize_config_module(config_module="buv.conf", version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=hydra)


def composed(*overrides: str) -> TrainConfig:
    return load_config(_compose(*overrides))


def sweep_params(experiment: str) -> dict[str, list[str]]:
    cfg = _compose(f"experiment={experiment}", hydra=True)
    params = OmegaConf.to_container(cfg.hydra.sweeper.params) or {}
    return {k: [s.strip() for s in str(v).split(",")] for k, v in params.items()}


def tricks(cfg: TrainConfig) -> tuple[bool, bool, bool, bool]:
    return (cfg.replay.kind == "prioritized", cfg.exploration.kind != "none",
            cfg.target_update.kind == "periodic", cfg.supervision.enabled)


def test_table2_sweeps_the_five_methods_over_seeds():
    params = sweep_params("table2")
    assert params == {"+table2_method": list(METHODS), "seed": ["0", "1", "2"]}
    assert composed("experiment=table2").logger.backend == "csv"


def test_every_paper_experiment_keeps_the_one_step_target_of_eq_14():
    assert composed().replay.n_steps == 3  # the default run's, not the paper's
    arms = [("experiment=table2", f"+table2_method={m}") for m in METHODS]
    arms += [("experiment=fig7", f"+fig7_algo={a}") for a in ("ddpg", "td3", "sac")]
    arms += [(f"experiment={e}",) for e in (*METHODS, "paper", "table3", "section7")]
    for arm in arms:
        assert composed(*arm).replay.n_steps == 1, arm


@pytest.mark.parametrize("method", list(METHODS))
def test_table2_arms_equal_the_table1_presets(method):
    arm = composed("experiment=table2", f"+table2_method={method}")
    alone = composed(f"experiment={method}")
    assert arm.algo.name == alone.algo.name == "ddpg"
    assert tricks(arm) == tricks(alone) == METHODS[method]


def test_methods_3_4_5_share_one_definition_of_the_asynchronous_target_periods():
    """Table I gives methods 3, 4 and 5 the same trick: one option file, FA = 10 > FQ = 1."""
    periods = {m: composed(f"experiment={m}").target_update for m in ("method3", "method4", "method5")}
    assert {(t.kind, t.fa, t.fq, t.tau) for t in periods.values()} == {("periodic", 10, 1, 0.005)}
    assert composed("experiment=method1").target_update.kind == "soft"
    assert composed().target_update.fa == 2  # the default's (and Fig. 7's) periods are not method 3's
    stated = [f.name for f in (CONF / "experiment").glob("*.yaml") if "fa:" in f.read_text()]
    assert stated == []  # no preset restates the periods


def test_methods_4_and_5_as_first_defined_still_compose():
    """The committed Table II runs of methods 4 and 5 ran periodic targets at the default FA = 2:
    filed as ``+table2_method=method4/5 target_update=periodic``, which compose to exactly that."""
    for method, noise in (("method4", "decay"), ("method5", "none")):
        cfg = composed("experiment=table2", f"+table2_method={method}", "target_update=periodic")
        assert (cfg.target_update.kind, cfg.target_update.fa, cfg.target_update.fq) == ("periodic", 2, 1)
        assert cfg.exploration.kind == noise and cfg.supervision.enabled
        assert cfg.replay.kind == "prioritized"


def test_fig7_sweeps_algorithms_by_supervision_over_seeds():
    params = sweep_params("fig7")
    assert params == {"+fig7_algo": ["ddpg", "td3", "sac"], "supervision": ["pid", "none"],
                      "seed": ["0", "1", "2"]}
    cfg = composed("experiment=fig7")
    assert cfg.logger.backend == "csv"
    assert cfg.replay.kind == "prioritized" and cfg.target_update.kind == "periodic"


@pytest.mark.parametrize("algo, noise", [("ddpg", "decay"), ("td3", "decay"), ("sac", "none")])
@pytest.mark.parametrize("supervision", ["pid", "none"])
def test_fig7_arms_pick_the_algorithm_and_its_exploration(algo, noise, supervision):
    cfg = composed("experiment=fig7", f"+fig7_algo={algo}", f"supervision={supervision}")
    assert cfg.algo.name == algo
    assert cfg.exploration.kind == noise            # SAC explores through its own sampling
    assert cfg.supervision.enabled is (supervision == "pid")
    assert cfg.replay.kind == "prioritized" and cfg.target_update.kind == "periodic"


def test_command_line_beats_the_sweep_presets():
    cfg = composed("experiment=fig7", "+fig7_algo=td3", "total_frames=60000", "seed=1")
    assert (cfg.total_frames, cfg.seed, cfg.algo.name) == (60000, 1, "td3")


@pytest.mark.parametrize("experiment", ["table3", "section7"])
def test_single_run_presets_are_the_default_training_on_a_static_target(experiment):
    """... with the paper's one-step TD target: the default's 3-step returns are ours."""
    cfg, default = composed(f"experiment={experiment}"), composed("replay.n_steps=1")
    assert cfg.algo.name == "ddpg"
    assert tricks(cfg) == (True, True, True, True)
    assert cfg.env.task.target.kind == "static"
    assert not cfg.env.disturbance.push.enabled
    assert cfg.total_frames == default.total_frames
    assert OmegaConf.to_container(OmegaConf.structured(cfg)) == \
        OmegaConf.to_container(OmegaConf.structured(default))
    assert not _compose(f"experiment={experiment}", hydra=True).hydra.sweeper.params
