"""Issue 19's training distribution and motion-aware observations: the target-motion mixture
(``task=mixture``), per-episode disturbances (``episode_prob``, ``gain_min``), the observation
history and previous command (``env.observation.history`` / ``.previous_action``) through the env,
the training config, the gymnasium env, ``buv-export`` and ``examples/deploy.py``."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import run_m
from torchrl.envs.utils import check_env_specs

import buv
from buv.config import ConfigError, load_config
from buv.envs import env_config
from buv.experiments.scenarios import SCENARIOS
from buv.sim.target import TargetConfig, TargetMotion
from buv.transforms._common import EventClock
from buv.validation import ConfigError as ValidationError

ROOT = Path(__file__).resolve().parents[1]
MIXTURE = {"target": {"kind": "mixture", "mixture": [1.0, 2.0, 1.0], "speed_min": 0.01,
                      "speed": 0.05}}


# --- the target-motion mixture --------------------------------------------------------------------
def test_mixture_draws_each_episodes_motion_by_its_weights_and_speed_in_range():
    cfg = TargetConfig(kind="mixture", mixture=[1.0, 2.0, 1.0], speed_min=0.01, speed=0.05)
    tm = TargetMotion(cfg, 40_000)
    g = torch.Generator().manual_seed(0)
    tm.reset(torch.ones(40_000, dtype=torch.bool), g)
    share = torch.bincount(tm.motion, minlength=3).double() / 40_000
    assert torch.allclose(share, torch.tensor([0.25, 0.5, 0.25], dtype=torch.float64), atol=0.01)
    speed = tm.vel.norm(dim=-1)
    assert bool((speed[tm.motion == 0] == 0).all())
    moving = speed[tm.motion != 0]
    assert float(moving.min()) >= 0.01 - 1e-6 and float(moving.max()) <= 0.05 + 1e-6
    assert float(moving.mean()) == pytest.approx(0.03, abs=5e-4)  # uniform in [0.01, 0.05]


def test_mixture_moves_each_target_as_its_own_motion():
    tm = TargetMotion(TargetConfig(kind="mixture", speed=0.03), 300)
    g = torch.Generator().manual_seed(1)
    tm.reset(torch.ones(300, dtype=torch.bool), g)
    v0 = tm.vel.clone()
    for _ in range(20):
        tm.step(0.2, g)
    static, line, walk = (tm.motion == k for k in range(3))
    assert bool((tm.pos[static] == 0).all())
    assert torch.allclose(tm.vel[line], v0[line])  # a line keeps its velocity
    assert torch.allclose(tm.pos[line], v0[line] * 0.2 * 20, atol=1e-5)
    assert not torch.allclose(tm.vel[walk], v0[walk])  # a random walk's velocity diffuses
    assert float(tm.vel[walk].norm(dim=-1).max()) <= TargetConfig().max_speed + 1e-6


def test_partial_reset_redraws_only_the_reset_vehicles_motion():
    tm = TargetMotion(TargetConfig(kind="mixture"), 64)
    g = torch.Generator().manual_seed(2)
    tm.reset(torch.ones(64, dtype=torch.bool), g)
    before, vel = tm.motion.clone(), tm.vel.clone()
    mask = torch.zeros(64, dtype=torch.bool)
    mask[:8] = True
    tm.reset(mask, g)
    assert torch.equal(tm.motion[8:], before[8:]) and torch.equal(tm.vel[8:], vel[8:])


@pytest.mark.parametrize("kind", ["line", "random_walk"])
def test_a_single_motion_draws_what_it_drew_before_the_mixture_existed(kind):
    """The committed results replay: with no speed range the heading is the one draw per reset."""
    cfg = TargetConfig(kind=kind)
    tm = TargetMotion(cfg, 16)
    tm.reset(torch.ones(16, dtype=torch.bool), torch.Generator().manual_seed(3))
    g = torch.Generator().manual_seed(3)
    heading = -math.pi + 2 * math.pi * torch.rand(16, generator=g)
    want = cfg.speed * torch.stack((torch.cos(heading), torch.sin(heading)), -1)
    assert torch.allclose(tm.vel, want)


@pytest.mark.parametrize("override, key", [
    ({"mixture": [1.0, 1.0]}, "task.target.mixture"),
    ({"mixture": [0.0, 0.0, 0.0]}, "task.target.mixture"),
    ({"mixture": [1.0, -1.0, 1.0]}, "task.target.mixture"),
    ({"speed_min": 0.06, "speed": 0.05}, "task.target.speed_min"),
    ({"kind": "mixture", "speed": 0.09}, "task.target.speed"),  # above a random walk's max_speed
    ({"kind": "circle"}, "task.target.kind"),
])
def test_bad_target_distribution_is_refused_naming_its_key(override, key):
    with pytest.raises((ConfigError, ValidationError), match=key.replace(".", r"\.")):
        env_config(task={"target": override})


# --- per-episode disturbances -----------------------------------------------------------------------
def test_episode_prob_zero_means_no_event_and_one_means_the_old_clock():
    off = EventClock(0.5, 2, seed=0, episode_prob=0.0)
    off.reset(torch.ones(256, dtype=torch.bool))
    assert not any(bool(off.tick(256, "cpu").any()) for _ in range(20))
    old, new = EventClock(0.2, 3, seed=4), EventClock(0.2, 3, seed=4, episode_prob=1.0, gain_min=1.0)
    for c in (old, new):
        c.reset(torch.ones(64, dtype=torch.bool))
    for _ in range(30):
        assert torch.equal(old.tick(64, "cpu"), new.tick(64, "cpu"))


def test_episode_prob_sets_the_share_of_disturbed_episodes_and_gain_their_size():
    c = EventClock(1.0, 1, seed=5, episode_prob=0.3, gain_min=0.25)
    c.reset(torch.ones(20_000, dtype=torch.bool))
    active = c.tick(20_000, "cpu")
    assert float(active.float().mean()) == pytest.approx(0.3, abs=0.015)
    assert float(c.gain.min()) >= 0.25 and float(c.gain.max()) <= 1.0
    assert float(c.gain.mean()) == pytest.approx(0.625, abs=0.01)


def test_push_magnitude_scales_with_the_episodes_gain():
    env = buv.make_env(512, seed=0, disturbance={"push": {"enabled": True, "prob": 1.0,
                                                          "gain_min": 0.0}})
    push = [t for t in env.transform if type(t).__name__ == "RandomPush"][0]
    env.rollout(2, break_when_any_done=False)
    force = push.wrench[:, :2].norm(dim=-1)
    assert torch.allclose(force, push.clock.gain * 1.0, atol=1e-5)
    assert float(force.min()) < 0.1 and float(force.max()) > 0.9


@pytest.mark.parametrize("key", ["episode_prob", "gain_min"])
def test_bad_episode_disturbance_is_refused_naming_its_key(key):
    with pytest.raises((ConfigError, ValidationError), match=rf"disturbance\.state\.{key}"):
        env_config(disturbance={"state": {"enabled": True, key: 1.5}})


def test_scenarios_own_the_training_distribution_keys():
    """A policy trained on the mixture and the mixed disturbances is evaluated on each scenario's
    own target and disturbances, not its training distribution's."""
    base = env_config(task=MIXTURE, disturbance={"push": {"enabled": True, "gain_min": 0.2,
                                                          "episode_prob": 0.3}})
    line = SCENARIOS["line"].env_config(base)
    assert line.task.target == TargetConfig(kind="line")
    push = SCENARIOS["push"].env_config(base).disturbance.push
    assert (push.enabled, push.episode_prob, push.gain_min) == (True, 1.0, 1.0)
    assert SCENARIOS["static"].env_config(base).disturbance.push.enabled is False


# --- the observation --------------------------------------------------------------------------------
HIST = {"history": 3, "previous_action": True}


def test_history_env_passes_the_spec_checks_and_has_the_stacked_size():
    env = buv.make_env(4, seed=0, task=MIXTURE, observation=HIST)
    check_env_specs(env)
    assert env.observation_spec["observation"].shape == (4, 24)
    assert env.env_config.observation.size == 24


def test_history_stacks_the_last_frames_newest_first_and_restarts_at_each_reset():
    env = buv.make_env(32, seed=1, task=MIXTURE, observation=HIST, task__max_steps=12)
    td = env.rollout(40, break_when_any_done=False)
    obs, nxt = td["observation"], td["next", "observation"]
    done = td["next", "done"].squeeze(-1)
    for t in range(1, 40):
        cont = ~done[:, t - 1]  # the vehicles that did not end at step t - 1
        assert torch.equal(obs[cont, t], nxt[cont, t - 1])
        assert torch.equal(nxt[cont, t, 8:], obs[cont, t, :16])  # the older frames shift back
        reset = done[:, t - 1]
        if reset.any():  # a fresh episode: its first frame three times
            first = obs[reset, t]
            assert torch.equal(first[:, 8:16], first[:, :8]) and torch.equal(first[:, 16:], first[:, :8])
            assert bool((first[:, 6:8] == 0).all())  # fins at rest
    assert bool(done.any())  # episodes of 12 steps: the resets were exercised
    # the frame's last two entries are the command the env executed last
    assert torch.equal(nxt[..., 6:8], td["next", "fin_command"])


def test_default_observation_is_eq_5_alone():
    env = buv.make_env(2, seed=0)
    assert env.observation_spec["observation"].shape == (2, 6)


def test_training_config_sizes_the_networks_from_the_observation():
    cfg = load_config({"env": {"observation": HIST}})
    assert cfg.model.obs_dim == 24
    assert load_config({}).model.obs_dim == 6
    with pytest.raises(ConfigError, match=r"model\.obs_dim"):
        load_config({"env": {"observation": HIST}, "model": {"obs_dim": 7}})


@pytest.mark.parametrize("bad", [0, -1, 65])
def test_bad_history_is_refused_naming_its_key(bad):
    with pytest.raises((ConfigError, ValidationError), match=r"observation\.history"):
        env_config(observation={"history": bad})


def test_gym_env_observation_space_follows_the_history():
    import gymnasium as gym

    env = gym.make("buv/Tracking-v0", observation=HIST)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (24,) and obs.shape == (24,)
    obs2, *_ = env.step(np.zeros(2, np.float32))
    assert np.array_equal(obs2[8:16], obs[:8])


# --- a trained history policy end to end ------------------------------------------------------------
TINY = ["num_envs=4", "total_frames=128", "collector.frames_per_batch=64",
        "collector.init_frames=64", "algo.batch_size=32", "env.task.max_steps=30",
        "eval.interval_frames=128", "eval.validation_starts=4", "eval.pid_baseline=false",
        "logger=none", "logger.progress_bar=false"]


def _tiny_run(tmp_path_factory, experiment: str) -> Path:
    """``python -m buv.train experiment=<experiment>`` for the TINY budget, in a fresh dir."""
    run_dir = tmp_path_factory.mktemp(experiment) / "run"
    proc = run_m("buv.train", f"experiment={experiment}", *TINY, f"hydra.run.dir={run_dir}",
                 timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return run_dir


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory) -> Path:
    """A tiny run of ``experiment=robust`` (mixture, mixed disturbances, 3 frames + command)."""
    return _tiny_run(tmp_path_factory, "robust")


def test_robust_run_trains_and_loads_with_the_stacked_observation(robust_run):
    policy = buv.load_policy(robust_run)
    assert policy.config.env.observation.size == 24 and policy.config.model.obs_dim == 24
    assert policy.config.env.task.target.kind == "mixture"
    assert policy(torch.zeros(5, 24)).shape == (5, 2)


def _episode(policy, steps=60, key="action"):
    """One line-target episode of ``policy`` in its own env: the sensor readings [T, 4] and
    ``key`` [T, 2] (the policy's action, or the env's executed ``("next", "fin_command")``)."""
    env = buv.make_env(1, cfg=policy.config.env, seed=3, task__target__kind="line",
                       disturbance__state__enabled=False, disturbance__control__enabled=False,
                       disturbance__push__enabled=False)
    with torch.no_grad():
        td = env.rollout(steps, policy, break_when_any_done=True)
    tb, vel = td["target_body"][0], td["vehicle_velocity"][0]
    sensor = torch.cat((tb[:, :2], vel[:, 0:1], vel[:, 2:3]), -1)
    return sensor, td[key][0]


def _deployed(onnx_file: Path):
    """``examples/deploy.py``'s ``Policy`` on ``onnx_file`` (numpy + onnxruntime, no torch)."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from deploy import Policy
    finally:
        sys.path.pop(0)
    return Policy(onnx_file)


@pytest.mark.skipif(importlib.util.find_spec("onnxruntime") is None,
                    reason="the [export] extra (onnx, onnxruntime) is not installed")
def test_exported_history_policy_acts_as_the_eager_one_over_a_whole_episode(robust_run, tmp_path):
    import json

    from buv.export import export_policy

    meta = export_policy(robust_run, "onnx", out=tmp_path / "policy.onnx")
    assert json.loads(Path(meta["json"]).read_text())["memory"]["inputs"]["memory"] == ["batch", 26]
    sensor, want = _episode(buv.load_policy(robust_run))
    onnx_policy = _deployed(tmp_path / "policy.onnx")
    for _ in range(2):  # reset() starts the second episode afresh
        onnx_policy.reset()
        got = np.stack([onnx_policy(s.numpy()) for s in sensor])
        np.testing.assert_allclose(got, want.numpy(), atol=1e-5)
    assert len(sensor) > 20


@pytest.fixture(scope="module")
def residual_run(tmp_path_factory) -> Path:
    """A tiny run of ``experiment=residual`` (robust's history + the retuned PID inside the env)."""
    return _tiny_run(tmp_path_factory, "residual")


def test_the_residual_preset_keeps_best_pt_by_the_validation_reward(residual_run):
    """``experiment=residual`` sets ``eval.selection=reward``: the loop ranks its evaluations by
    (success, reward), with no steps term, in the score ``best.pt`` keeps."""
    best = torch.load(residual_run / "checkpoints" / "best.pt", weights_only=True)
    assert best["config"]["eval"]["selection"] == "reward"
    assert len(best["counters"]["best_score"]) == 2


def test_the_residual_preset_trains_on_static_and_line_targets_three_to_one(residual_run):
    """``experiment=residual`` keeps robust's mixture task and speeds with the weights of lever
    L51: static and line targets 3 : 1, no random walk."""
    best = torch.load(residual_run / "checkpoints" / "best.pt", weights_only=True)
    target = best["config"]["env"]["task"]["target"]
    assert (target["kind"], target["mixture"]) == ("mixture", [3.0, 1.0, 0.0])
    assert (target["speed_min"], target["speed"]) == (0.01, 0.05)


@pytest.mark.skipif(importlib.util.find_spec("onnxruntime") is None,
                    reason="the [export] extra (onnx, onnxruntime) is not installed")
def test_exported_residual_policy_commands_what_the_env_executed_over_a_whole_episode(
        residual_run, tmp_path):
    """``experiment=residual``'s graph holds the history, the last command and the PID with the
    preset's gains: through ``examples/deploy.py`` it gives the fins the env executed (the PID
    plus the scaled correction), step by step, twice (the PID's memory restarts with ``reset``)."""
    from buv.control import PIDConfig
    from buv.export import export_policy

    meta = export_policy(residual_run, "onnx", out=tmp_path / "policy.onnx")
    saved = json.loads(Path(meta["json"]).read_text())
    assert saved["memory"]["layout"] == {"observation": 24, "fins": 2, "pid_state": 5}
    policy = buv.load_policy(residual_run)
    cfg = policy.config.env.residual
    assert saved["in_graph"]["residual"]["gains"]["p_r"] == cfg.pid.p_r != PIDConfig().p_r
    sensor, want = _episode(policy, key=("next", "fin_command"))
    onnx_policy = _deployed(tmp_path / "policy.onnx")
    for _ in range(2):
        onnx_policy.reset()
        got = np.stack([onnx_policy(s.numpy()) for s in sensor])
        np.testing.assert_allclose(got, want.numpy(), atol=1e-5)
    assert len(sensor) > 20


# --- the Section VII study ----------------------------------------------------------------------------
def test_section7_grid_is_every_scenario_from_random_starts_then_the_shaped_ones():
    from buv.experiments.section7 import GOMPERTZ_SCENARIOS, grid

    g = grid(8)
    assert [c.name for c in g] == [*SCENARIOS, *(f"{s}-gompertz" for s in GOMPERTZ_SCENARIOS)]
    assert all(c.starts == "random" and c.episodes == 8 for c in g)
    assert [c.gompertz for c in g] == [False] * len(SCENARIOS) + [True] * len(GOMPERTZ_SCENARIOS)
    assert [c.name for c in grid(2, scenarios=["line", "push"])] == ["line", "push", "line-gompertz"]


def _goal_rows(cond, scenario, seed, controller, reward, success, err):
    import pandas as pd

    return pd.DataFrame({"condition": cond, "scenario": scenario, "controller": controller,
                         "unit": f"{controller}-{seed}", "policy_seed": seed, "episode": range(4),
                         "cumulative_reward": reward, "success": success, "reached": True,
                         "err_mean_mm": err})


def test_seed_goal_needs_reward_and_success_at_the_pids_and_the_line_and_walk_extras():
    import pandas as pd

    from buv.experiments.studies import _seed_goal

    pid = [_goal_rows(c, c, float("nan"), "pid", 100.0, [True, True, False, False], 10.0)
           for c in ("static", "line", "random_walk")]
    pol = [_goal_rows("static", "static", 0, "policy", 101.0, [True, True, True, False], 9.0),
           _goal_rows("line", "line", 0, "policy", 150.0, [True, True, True, False], 9.0),  # 75%
           _goal_rows("random_walk", "random_walk", 0, "policy", 100.0, [True, True, False, False], 9.0),
           _goal_rows("static", "static", 1, "policy", 99.0, [True] * 4, 9.0),  # less reward
           _goal_rows("line", "line", 1, "policy", 150.0, [True] * 4, 9.0),
           _goal_rows("random_walk", "random_walk", 1, "policy", 120.0, [True] * 4, 11.0)]  # err
    df = pd.concat([*pol, *pid], ignore_index=True)
    text = "\n".join(_seed_goal({"comparison": {"baselines": ["pid"]}}, df))
    assert "| static | 0 | 101.0 | 100.0 | 0.75 | 0.50 | 9.0 | 10.0 | yes |" in text
    assert "| line | 0 | 150.0 | 100.0 | 0.75 | 0.50 | 9.0 | 10.0 | no |" in text
    assert "| random_walk | 0 | 100.0 | 100.0 | 0.50 | 0.50 | 9.0 | 10.0 | yes |" in text
    assert "missed: seed 0: line; seed 1: static, random_walk." in text
    assert "by 0 of 2 seeds" in text
    # a shaped condition (eq. 21) is not in the goal, however far behind the policy is there
    shaped = [_goal_rows("line-gompertz", "line", 0, "policy", -90.0, False, 9.0),
              _goal_rows("line-gompertz", "line", float("nan"), "pid", 100.0, True, 9.0)]
    df = pd.concat([df.assign(gompertz=False), *(d.assign(gompertz=True) for d in shaped)],
                   ignore_index=True)
    text = "\n".join(_seed_goal({"comparison": {"baselines": ["pid"]}}, df))
    assert "line-gompertz" not in text and "missed: seed 0: line; seed 1: static, random_walk." in text
    # a further baseline gets the count alone: here one the policy beats everywhere but the line
    weak = [_goal_rows(c, c, float("nan"), "pid-stiff", 90.0, [True, False, False, False], 12.0)
            for c in ("static", "line", "random_walk")]
    df = pd.concat([df, *(d.assign(gompertz=False) for d in weak)], ignore_index=True)
    text = "\n".join(_seed_goal({"comparison": {"baselines": ["pid", "pid-stiff"]}}, df))
    assert "missed: seed 0: line; seed 1: static, random_walk." in text  # the table is pid's
    assert text.endswith("Against pid-stiff: goal met on every condition by 1 of 2 seeds; "
                         "missed: seed 0: line.")


def test_section7_pids_are_the_tuned_gains_and_those_with_p_and_d_stiffer():
    from buv.control import PIDConfig
    from buv.experiments.section7 import BASELINES, STIFFNESS, pids

    tuned, stiff = (u.controller.info["gains"] for u in pids())
    assert [(u.group, u.controller.label) for u in pids()] == [(b, b) for b in BASELINES]
    assert BASELINES == ("pid", "pid-stiff")
    assert tuned == PIDConfig().to_dict() and STIFFNESS == 1.5
    assert stiff == pytest.approx({**tuned, "p_r": 7.56, "d_r": 14.4, "p_x": 32.4, "d_x": 66.6})
    _, yaw = (u.controller.info["gains"] for u in pids(1.25, yaw_stiffness=2.0))
    assert yaw == pytest.approx({**tuned, "p_r": 10.08, "d_r": 19.2, "p_x": 27.0, "d_x": 55.5})


def test_section7_study_runs_through_its_command_and_the_report_recomputes_it(robust_run, tmp_path):
    from buv.experiments.section7 import main
    from buv.experiments.studies import TABLE_FILE, report_study

    out = tmp_path / "s7"
    assert main(["--checkpoints", str(robust_run), "--out", str(out), "--random-starts", "2",
                 "--scenarios", "static", "line", "--resamples", "20"]) == 0
    table = (out / TABLE_FILE).read_text()
    goal = table.split("## The goal per policy seed")[1]
    assert "| line | 0 |" in goal and "| line-gompertz | 0 |" not in goal  # shaped: not in the goal
    assert "| line | pid-stiff |" in table and "Against pid-stiff: goal met" in table
    assert report_study(out) == table
    assert main(["--checkpoints", str(robust_run), "--out", str(out), "--scenarios", "circle"]) == 2
    assert main(["--checkpoints", str(robust_run), "--out", str(out), "--stiffness", "0"]) == 2
    assert main(["--checkpoints", str(robust_run), "--out", str(out), "--yaw-stiffness", "nan"]) == 2


def test_meets_goal_is_issue_19s_bar_per_condition():
    from buv.experiments.studies import meets_goal

    ref = (100.0, 0.5, 36.0)
    assert meets_goal("static", (100.0, 0.5, 99.0), ref)  # ties meet; the error counts on the walk only
    assert not meets_goal("static", (99.9, 1.0, 1.0), ref) and not meets_goal("push", (120.0, 0.4, 1.0), ref)
    assert not meets_goal("line", (120.0, 0.79, 1.0), ref) and meets_goal("line", (120.0, 0.8, 1.0), ref)
    assert not meets_goal("random_walk", (120.0, 0.5, 36.0), ref)  # the error must be below
    assert not meets_goal("random_walk", (120.0, 0.5, float("nan")), ref)  # never reached
    assert meets_goal("random_walk", (120.0, 0.5, 35.9), ref)


def test_pid_family_runs_every_gain_pair_against_the_tuned_pid_and_chooses_by_the_goal(tmp_path):
    from buv.experiments.pid_family import main
    from buv.experiments.studies import TABLE_FILE, report_study

    out = tmp_path / "pf"
    assert main(["--factors", "2", "1", "--random-starts", "1", "--scenarios", "static", "push",
                 "--out", str(out)]) == 0
    study = json.loads((out / "study.json").read_text())
    gains = {c["unit"]: c["gains"] for c in study["controllers"]}
    assert list(gains) == ["pid", "x1-r2", "x2-r1", "x2-r2"] and study["seed"] == 1
    assert gains["x2-r1"] == pytest.approx({**gains["pid"], "p_x": 43.2, "d_x": 88.8})
    assert gains["x1-r2"] == pytest.approx({**gains["pid"], "p_r": 10.08, "d_r": 19.2})
    table = (out / TABLE_FILE).read_text()
    assert report_study(out) == table
    rows = [r.split(" | ") for r in table.split("## Each gain set against pid")[1].splitlines()
            if r.startswith("| x") or r.startswith("| pid")]
    assert len(rows) == 4
    ok = [r[0][2:] for r in rows if r[-1] == "yes |"]
    assert all(float(r[1]) >= 0 and float(r[2]) >= 0 for r in rows if r[0][2:] in ok)
    assert (f"Chosen: **{ok[0]}**" if ok else "Chosen: none") in table
    for bad in (["--factors", "2"], ["--factors", "1", "0"], ["--factors", "1", "nan"]):
        assert main([*bad, "--out", str(tmp_path / "x")]) == 2
