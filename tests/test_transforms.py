"""The MDP transforms: observation (eq. 5), reward (eq. 7), Gompertz shaping (eq. 21),
disturbances and success metrics."""

import math

import pytest
import torch
from tensordict import TensorDict

import buv
from buv.transforms import (
    ObservationConfig,
    RewardConfig,
    TrackingReward,
    TrackingState,
    gompertz,
    round_half_away,
)

P_C = (0.4, 0.0)


@pytest.mark.parametrize("f, expected", [
    (0.1, 0.1), (0.5, 0.2), (0.9, 0.4), (1.0, 0.6), (-1.0, -0.6), (0.04, 0.0), (0.06, 0.1),
    (-0.06, -0.1), (0.0, 0.0), (-0.5, -0.2), (0.05, 0.1), (-0.05, -0.1),
])
def test_gompertz_matches_the_paper_values(f, expected):
    assert gompertz(torch.tensor([f])).item() == pytest.approx(expected, abs=1e-6)


def test_gompertz_is_odd_monotone_and_quantised():
    f = torch.linspace(-1, 1, 2001)
    g = gompertz(f)
    torch.testing.assert_close(g, -gompertz(-f))
    assert (g[1:] >= g[:-1]).all()
    assert torch.allclose(g * 10, (g * 10).round(), atol=1e-5)
    assert g.abs().max() <= 0.6 + 1e-6


def test_round_half_away_from_zero():
    x = torch.tensor([0.5, 1.5, 2.5, -0.5, -2.5, 0.49, -0.51])
    torch.testing.assert_close(round_half_away(x), torch.tensor([1., 2., 3., -1., -3., 0., -1.]))


def test_gompertz_transform_shapes_the_executed_action_only():
    env = buv.make_env(3, seed=0, shaping={"gompertz": True})
    td = env.reset()
    action = torch.tensor([[1.0, 0.5], [-0.9, 0.06], [0.04, -1.0]])
    out = env.step(td.set("action", action.clone()))
    torch.testing.assert_close(out["action"], action)  # the policy's raw action is kept
    torch.testing.assert_close(out["next", "fin_command"],
                               torch.tensor([[0.6, 0.2], [-0.4, 0.1], [0.0, -0.6]]))


def _raw(tb, vel, in_tol=False, terminated=False):
    return TensorDict({
        "target_body": torch.tensor([tb], dtype=torch.float32),
        "vehicle_velocity": torch.tensor([vel], dtype=torch.float32),
        "in_tolerance": torch.tensor([[in_tol]]),
        "terminated": torch.tensor([[terminated]]),
    }, [1])


def test_reward_hand_computed_far_from_the_goal():
    # target at (0.7, 0.4) m: dP = (0.3, 0.4) -> 0.5 m; bearing atan2(0.4, 0.7); u = 0.1, r = 0.2
    cfg = RewardConfig(rho1=0.5, rho2=2.0, rho3=[1.0, 3.0])
    bearing = math.atan2(0.4, 0.7)
    td = _raw([0.7, 0.4, bearing], [0.1, 0.05, 0.2])
    out = TrackingReward(P_C, cfg)._step(td.clone(), td)
    expected = 0 - 0.5 * bearing - 2.0 * 0.5 - (0.1 ** 2 + 3.0 * 0.2 ** 2)
    assert out["reward"].item() == pytest.approx(expected, rel=1e-5)
    assert out["reward_position"].item() == pytest.approx(-1.0, rel=1e-5)
    assert out["reward_energy"].item() == pytest.approx(-(0.01 + 0.12), rel=1e-5)


def test_reward_inside_tolerance_earns_r0_and_lost_pays_the_penalty():
    cfg = RewardConfig()
    td = _raw([0.405, 0.0, 0.0], [0.0, 0.0, 0.0], in_tol=True)
    out = TrackingReward(P_C, cfg)._step(td.clone(), td)
    assert out["reward"].item() == pytest.approx(1.0 - 2.0 * 0.005, rel=1e-5)
    td = _raw([0.405, 0.0, 0.0], [0.0, 0.0, 0.0], terminated=True)
    out = TrackingReward(P_C, cfg)._step(td.clone(), td)
    assert out["reward"].item() == pytest.approx(-50.0 - 2.0 * 0.005, rel=1e-5)
    assert out["reward_lost"].item() == -50.0


def test_observation_is_eq5_scaled():
    cfg = ObservationConfig(scale=[0.4, 0.3, 0.8, 0.15, 0.4])
    bearing = math.atan2(-0.12, 0.52)
    td = TensorDict({"target_body": torch.tensor([[0.52, -0.12, bearing]]),
                     "vehicle_velocity": torch.tensor([[0.03, 0.01, -0.2]])}, [1])
    obs = TrackingState(P_C, 0.015, cfg)._call(td)["observation"][0]
    expected = torch.tensor([0.0, 0.12 / 0.4, -0.12 / 0.3, bearing / 0.8, 0.03 / 0.15, -0.2 / 0.4])
    torch.testing.assert_close(obs, expected)
    td["target_body"] = torch.tensor([[0.41, 0.005, 0.0122]])
    assert TrackingState(P_C, 0.015, cfg)._call(td)["observation"][0, 0] == 1.0


def test_state_disturbance_corrupts_the_observation_but_not_the_reward():
    kw = dict(seed=0, task={"start": {"mode": "fixed"}})
    clean = buv.make_env(4, **kw)
    noisy = buv.make_env(4, disturbance={"state": {"enabled": True, "prob": 1.0, "std_mm": 50.0}}, **kw)
    a = clean.rollout(5, policy=lambda td: td.set("action", torch.zeros(4, 2)))
    b = noisy.rollout(5, policy=lambda td: td.set("action", torch.zeros(4, 2)))
    torch.testing.assert_close(a["next", "reward"], b["next", "reward"])
    torch.testing.assert_close(a["next", "vehicle_pose"], b["next", "vehicle_pose"])
    err = (a["next", "target_body"][..., :2] - b["next", "target_body"][..., :2]) * 1000
    assert b["next", "state_disturbance_active"].all()
    assert 25 < err.std().item() < 75  # 50 mm noise
    assert not torch.equal(a["next", "observation"], b["next", "observation"])


def test_control_disturbance_perturbs_the_executed_frequencies_at_random_moments():
    env = buv.make_env(256, seed=0, disturbance={"control": {"enabled": True, "prob": 0.1,
                                                             "duration": 3, "std": 0.5}})
    td = env.rollout(40, policy=lambda td: td.set("action", torch.zeros(256, 2)),
                     break_when_any_done=False)
    active = td["next", "control_disturbance_active"][..., 0]
    cmd = td["next", "fin_command"]
    frac = active.float().mean().item()
    assert 0.1 < frac < 0.4  # p = 0.1 per step, 3-step events
    assert (cmd[~active] == 0).all()
    assert cmd[active].std().item() == pytest.approx(0.5, rel=0.2)


def test_pushes_move_a_vehicle_at_rest():
    still = buv.make_env(64, seed=0)
    pushed = buv.make_env(64, seed=0, disturbance={"push": {"enabled": True, "prob": 0.2, "force": 1.0}})
    zero = lambda td: td.set("action", torch.zeros(64, 2))  # noqa: E731
    a = still.rollout(20, policy=zero, break_when_any_done=False)
    b = pushed.rollout(20, policy=zero, break_when_any_done=False)
    assert (a["next", "vehicle_velocity"] == 0).all()
    moved = b["next", "vehicle_velocity"].abs().amax((1, 2)) > 1e-3
    was_pushed = b["next", "push_active"].any(1)[..., 0]
    assert torch.equal(moved, was_pushed) and was_pushed.any()


def test_disturbance_clocks_reset_with_their_vehicles():
    env = buv.make_env(4, seed=0, disturbance={"control": {"enabled": True, "prob": 1.0, "duration": 50}})
    td = env.reset()
    td = env.step(td.set("action", torch.zeros(4, 2)))["next"]
    assert td["control_disturbance_active"].all()
    mask = torch.tensor([[True], [False], [True], [False]])
    reset = env.reset(td.set("_reset", mask))
    torch.testing.assert_close(reset["control_disturbance_active"], ~mask)


def test_metrics_count_control_steps_and_hold():
    env = buv.make_env(1, seed=0)
    td = env.reset()
    assert td["steps_to_reach"].item() == -1 and not td["reached"].item()
    # drive the env's flag by hand through three steps: out, in, in
    metrics = [t for t in env.transform if type(t).__name__ == "TrackingMetrics"][0]
    root = td.clone()
    for step, flag in enumerate([False, True, True, False], start=1):
        nxt = root.clone().set("in_tolerance", torch.tensor([[flag]])).set(
            "step_count", torch.tensor([[step]]))
        nxt = metrics._step(root, nxt)
        root = nxt
    assert root["reached"].item()
    assert root["steps_to_reach"].item() == 2
    assert root["steps_in_tolerance"].item() == 2


# --- the residual action space (env.residual) -----------------------------------------------------
def _pid_rollout(steps, **env_kw):
    from buv.control import make_pid
    from buv.envs import env_config

    ec = env_config(None, **env_kw)
    pid = make_pid(None, ec.sim, ec.task, out_key="action")
    env = buv.make_env(8, cfg=ec, seed=3, transforms=[pid.make_primer()])
    return env.rollout(steps, pid, break_when_any_done=False)


def _zero(td):
    return td.set("action", torch.zeros(*td.batch_size, 2))


@pytest.mark.parametrize("before_clip", [False, True])
def test_residual_with_a_zero_action_is_the_pid_bit_for_bit_across_resets(before_clip):
    """A zero correction executes the PID of eq. 17 exactly: the same fin commands and rewards
    as the PID baseline on the same starts, through the resets of 40-step episodes (the PID's
    integrals and previous errors restart with each episode, as the baseline's primer does)."""
    kw = {"task": {"max_steps": 40, "start": {"mode": "random"}}}
    ref = _pid_rollout(130, **kw)
    env = buv.make_env(8, seed=3, residual={"enabled": True, "before_clip": before_clip}, **kw)
    got = env.rollout(130, _zero, break_when_any_done=False)
    assert ref["next", "done"].any(1).all()  # every vehicle was reset at least once
    assert torch.equal(got["next", "fin_command"], ref["next", "fin_command"])
    assert torch.equal(got["next", "reward"], ref["next", "reward"])
    assert torch.equal(got["action"], torch.zeros_like(got["action"]))  # the agent's action is kept


def test_residual_adds_the_scaled_correction_and_clips_then_the_shaping_acts_on_the_sum():
    from buv.control import make_pid
    from buv.envs import env_config

    ec = env_config(None, residual={"enabled": True, "scale": 0.5}, shaping={"gompertz": True})
    env = buv.make_env(3, cfg=ec, seed=0)
    td = env.reset()
    pid = make_pid(None, ec.sim, ec.task)
    pid_action, _ = pid.control(td["target_body"], torch.zeros(3, pid.state_dim))
    action = torch.tensor([[1.0, -1.0], [0.2, 0.4], [-1.0, 1.0]])
    out = env.step(td.set("action", action.clone()))
    expected = gompertz((pid_action + 0.5 * action).clamp(-1, 1))
    torch.testing.assert_close(out["next", "fin_command"], expected)
    torch.testing.assert_close(out["action"], action)


def test_residual_before_clip_adds_the_correction_to_the_pids_sums_so_saturation_holds():
    """``before_clip``: the correction goes onto eq. 17's weighted sums, then the clip; from the
    reset starts the PID's sums are far beyond +-1, so the command stays saturated whatever the
    correction, where the default (correction after the PID's clip) moves it by the full scale."""
    from buv.control import make_pid
    from buv.envs import env_config

    action = torch.tensor([[1.0, -1.0], [0.2, 0.4], [-1.0, 1.0]])
    fins = {}
    for before_clip in (False, True):
        ec = env_config(None, residual={"enabled": True, "scale": 0.5, "before_clip": before_clip})
        env = buv.make_env(3, cfg=ec, seed=0)
        td = env.reset()
        pid = make_pid(None, ec.sim, ec.task)
        sums, _ = pid.control(td["target_body"], torch.zeros(3, pid.state_dim), clip=False)
        clipped, _ = pid.control(td["target_body"], torch.zeros(3, pid.state_dim))
        assert torch.equal(clipped, sums.clamp(-1, 1))
        fins[before_clip] = env.step(td.set("action", action.clone()))["next", "fin_command"]
    assert (sums.abs() > 1 + 0.5).all()  # saturated beyond the correction's reach
    torch.testing.assert_close(fins[True], (sums + 0.5 * action).clamp(-1, 1))
    torch.testing.assert_close(fins[True], sums.sign())
    torch.testing.assert_close(fins[False], (clipped + 0.5 * action).clamp(-1, 1))
    assert not torch.equal(fins[True], fins[False])


def test_residual_penalty_takes_the_squared_correction_off_the_reward_and_evaluations_drop_it():
    """``penalty``: the reward the agent learns from is eq. 7's less ``penalty * ||scale a||^2``
    per vehicle, the episode sum with it; every evaluation env (``fixed_starts`` /
    ``random_starts``) reports eq. 7's reward, whatever the training config's penalty."""
    from buv import evaluation
    from buv.envs import env_config
    from buv.validation import ConfigError

    action = torch.tensor([[1.0, -1.0], [0.2, 0.4], [0.0, 0.0]])
    out = {}
    for penalty in (0.0, 2.0):
        ec = env_config(None, residual={"enabled": True, "scale": 0.5, "penalty": penalty})
        env = buv.make_env(3, cfg=ec, seed=0)
        td = env.reset()
        out[penalty] = env.step(td.set("action", action.clone()))["next"]
    assert torch.equal(out[0.0]["fin_command"], out[2.0]["fin_command"])
    expected = out[0.0]["reward"] - 2.0 * (0.5 * action).square().sum(-1, keepdim=True)
    torch.testing.assert_close(out[2.0]["reward"], expected)
    torch.testing.assert_close(out[2.0]["episode_reward"], expected)
    assert out[2.0]["reward"][2] == out[0.0]["reward"][2]  # a zero correction costs nothing
    for starts in (evaluation.fixed_starts, evaluation.random_starts):
        assert starts(ec).residual.penalty == 0.0 and ec.residual.penalty == 2.0
    with pytest.raises(ConfigError, match=r"residual.penalty=-1.0"):
        env_config(None, residual={"enabled": True, "penalty": -1.0})


def test_train_rho2_weighs_the_position_error_more_in_training_and_evaluations_drop_it():
    """``reward.train_rho2``: the training reward's position term is -(rho_2 + train_rho2) ||dP||
    (the other terms as eq. 7's); every evaluation env reports eq. 7 with rho_2 alone."""
    from buv import evaluation
    from buv.envs import env_config
    from buv.validation import ConfigError

    out = {}
    for extra in (0.0, 8.0):
        ec = env_config(None, reward={"train_rho2": extra})
        env = buv.make_env(4, cfg=ec, seed=0)
        td = env.reset()
        out[extra] = env.step(td.set("action", torch.full((4, 2), 0.3)))["next"]
    assert torch.equal(out[0.0]["target_body"], out[8.0]["target_body"])
    rho2 = env_config(None).reward.rho2
    torch.testing.assert_close(out[8.0]["reward_position"], out[0.0]["reward_position"] * (rho2 + 8.0) / rho2)
    torch.testing.assert_close(out[8.0]["reward"] - out[0.0]["reward"],
                               out[8.0]["reward_position"] - out[0.0]["reward_position"])
    assert (out[8.0]["reward"] < out[0.0]["reward"]).all()  # every start is off the target
    for starts in (evaluation.fixed_starts, evaluation.random_starts):
        assert starts(ec).reward.train_rho2 == 0.0 and ec.reward.train_rho2 == 8.0
    with pytest.raises(ConfigError, match=r"reward.train_rho2=-1.0"):
        env_config(None, reward={"train_rho2": -1.0})


def test_residual_state_is_zeroed_only_for_the_vehicles_reset():
    from buv.transforms import ResidualPID

    env = buv.make_env(4, seed=0, residual={"enabled": True})
    td = env.reset()
    for _ in range(3):
        td = env.step(_zero(td))["next"]
    (res,) = [t for t in env.transform if isinstance(t, ResidualPID)]
    before = res.state.clone()
    assert (before[:, 4] == 1).all()  # has_prev after the first step
    mask = torch.tensor([True, False, True, False])
    env.reset(TensorDict({"_reset": mask[:, None]}, [4]))
    assert torch.equal(res.state[mask], torch.zeros_like(res.state[mask]))
    assert torch.equal(res.state[~mask], before[~mask])


def test_residual_refuses_the_pid_as_supervisor_or_warm_up_and_the_baseline_runs_without_it():
    from buv import compose_config as compose
    from buv.envs import env_config
    from buv.experiments.controllers import pid_controller
    from buv.validation import ConfigError

    with pytest.raises(ConfigError, match=r"supervision.enabled=True is not allowed: "
                                          r"supervision.enabled must be false with env.residual"):
        compose(["env.residual.enabled=true"])
    with pytest.raises(ConfigError, match=r"collector.init_policy='pid' is not allowed"):
        compose(["env.residual.enabled=true", "supervision=none", "collector.init_policy=pid"])
    assert compose(["env.residual.enabled=true", "supervision=none"]).env.residual.enabled
    ec = env_config(None, residual={"enabled": True})
    assert not pid_controller(base_env=ec).base_env.residual.enabled and ec.residual.enabled
