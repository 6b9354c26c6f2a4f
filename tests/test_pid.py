"""The PID supervisor of eq. 17 (buv.control.pid) and its tuner's evaluation (buv.experiments.tune_pid)."""

import math

import pytest
import torch

torch.set_num_threads(1)

from tensordict import TensorDict  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402
from torchrl.envs.utils import check_env_specs, step_mdp  # noqa: E402

from buv.config import load_config  # noqa: E402
from buv.control import PIDConfig, PIDSupervisor  # noqa: E402
from buv.envs.task import StartConfig, TaskConfig  # noqa: E402
from buv.envs.tracking import BUVTrackingEnv  # noqa: E402
from buv.experiments.tune_pid import evaluate, quantize  # noqa: E402

DT = 0.25
PAPER_STARTS = [(300, 200), (300, -200), (800, 200), (800, -200)]


def paper_env(pid: PIDSupervisor, num_envs: int = 4, starts_mm=None) -> TransformedEnv:
    """The paper's fixed starts (vehicle i gets start i) with the PID's state primer appended."""
    start = StartConfig(mode="fixed") if starts_mm is None else StartConfig(mode="fixed",
                                                                             fixed_mm=starts_mm)
    task = TaskConfig(start=start)
    return TransformedEnv(BUVTrackingEnv(task=task, num_envs=num_envs, seed=0), pid.make_primer())


def target(x, y):
    """A target_body row for a target at body-frame (x, y) [m]."""
    return [x, y, math.atan2(y, x)]


def act(pid, rows, state=None):
    td = TensorDict({"target_body": torch.tensor(rows, dtype=torch.float32)}, batch_size=[len(rows)])
    if state is not None:
        td["pid_state"] = state
    return pid(td)


# --- sign convention ---------------------------------------------------------------------------
def test_sign_convention_of_the_law():
    pid = PIDSupervisor()
    a = act(pid, [target(0.4, 0.1), target(0.4, -0.1), target(1.0, 0.0), target(0.2, 0.0)])
    f = a["pid_action"]
    assert f[0, 0] > f[0, 1]  # target to starboard (dpsi > 0): stronger left fin, turn right
    assert f[1, 0] < f[1, 1]  # to port: turn left
    assert (f[2] > 0).all()  # far ahead: both fins forward
    assert (f[3] < 0).all()  # too close: both backward
    assert (f.abs() <= 1).all()


def test_sign_convention_in_the_sim():
    """From (300, +200) mm, heading pi, the target is to starboard; the PID must turn the vehicle
    right (r > 0) and the bearing must shrink. Far ahead it must swim forward."""
    pid = PIDSupervisor(out_key="action")
    env = paper_env(pid, num_envs=1)
    td = env.reset()
    bearing0 = td["target_body"][0, 2].clone()
    assert bearing0 > 0.5
    pid(td)
    assert td["action"][0, 0] > td["action"][0, 1]
    for _ in range(6):
        td = step_mdp(env.step(pid(td)))
    assert td["vehicle_velocity"][0, 2] > 0  # turning clockwise = to starboard
    assert td["target_body"][0, 2] < bearing0 - 0.03
    # From (800, 0) mm the target is 0.8 m dead ahead: both fins forward, the vehicle swims on.
    env = paper_env(pid, num_envs=1, starts_mm=[[800.0, 0.0]])
    td = env.reset()
    pid(td)
    assert (td["action"] > 0).all()
    for _ in range(6):
        td = step_mdp(env.step(pid(td)))
    assert td["vehicle_velocity"][0, 0] > 0.01


# --- eq. 17 arithmetic -------------------------------------------------------------------------
def test_eq17_hand_case_two_steps():
    cfg = PIDConfig(p_r=2.0, i_r=0.5, d_r=0.1, p_x=3.0, i_x=0.4, d_x=0.2,
                    rho_r1=1.0, rho_r2=0.5, rho_x1=0.8, rho_x2=1.2)
    pid = PIDSupervisor(cfg, control_dt=DT, workspace_center=(0.4, 0.0))
    # Step 1: dpsi = 0.1 rad, dx = 0.5 - 0.4 = 0.1 m; integrals 0.1 * 0.25; no derivative yet.
    td = act(pid, [[0.5, 0.0, 0.1]])
    f_r = 2.0 * 0.1 + 0.5 * 0.025  # 0.2125
    f_x = 3.0 * 0.1 + 0.4 * 0.025  # 0.31
    expect1 = [1.0 * f_r + 0.8 * f_x, 0.5 * -f_r + 1.2 * f_x]  # 0.4605, 0.26575
    torch.testing.assert_close(td["pid_action"][0], torch.tensor(expect1))
    torch.testing.assert_close(td["next", "pid_state"][0],
                               torch.tensor([0.025, 0.025, 0.1, 0.1, 1.0]))
    # Step 2: dpsi = 0.06, dx = 0.06; integrals 0.04; derivatives (0.06 - 0.1) / 0.25 = -0.16.
    td = act(pid, [[0.46, 0.0, 0.06]], state=td["next", "pid_state"])
    f_r = 2.0 * 0.06 + 0.5 * 0.04 + 0.1 * -0.16  # 0.124
    f_x = 3.0 * 0.06 + 0.4 * 0.04 + 0.2 * -0.16  # 0.164
    expect2 = [f_r + 0.8 * f_x, -0.5 * f_r + 1.2 * f_x]  # 0.2552, 0.1348
    torch.testing.assert_close(td["pid_action"][0], torch.tensor(expect2))
    torch.testing.assert_close(td["next", "pid_state"][0],
                               torch.tensor([0.04, 0.04, 0.06, 0.06, 1.0]))


def test_clip_and_anti_windup():
    cfg = PIDConfig(p_r=0.0, i_r=1.0, d_r=0.0, p_x=100.0, i_x=0.0, d_x=0.0, int_limit_r=0.05)
    pid = PIDSupervisor(cfg)
    state = None
    for _ in range(5):
        td = act(pid, [[1.4, 0.0, 0.5]], state)
        state = td["next", "pid_state"]
    assert state[0, 0].item() == pytest.approx(0.05)  # int dpsi clamped at int_limit_r
    torch.testing.assert_close(td["pid_action"][0], torch.tensor([1.0, 1.0]))  # clipped


def test_per_vehicle_gains_match_scalar_configs():
    step1 = [target(0.7, 0.1), target(0.3, -0.05)]
    step2 = [target(0.6, 0.08), target(0.32, -0.04)]
    gains = torch.tensor([[4.0, 0.1, 4.0, 15.0, 0.2, 20.0], [2.0, 0.0, 1.0, 5.0, 0.0, 3.0]])
    batched = PIDSupervisor(gains=gains)
    b2 = act(batched, step2, act(batched, step1)["next", "pid_state"])
    for k in range(2):
        names = ("p_r", "i_r", "d_r", "p_x", "i_x", "d_x")
        single = PIDSupervisor(PIDConfig(**dict(zip(names, gains[k].tolist(), strict=True))))
        s2 = act(single, step2[k:k + 1], act(single, step1[k:k + 1])["next", "pid_state"])
        torch.testing.assert_close(b2["pid_action"][k], s2["pid_action"][0])
        torch.testing.assert_close(b2["next", "pid_state"][k], s2["next", "pid_state"][0])


@pytest.mark.parametrize("field,value", [("p_r", float("nan")), ("d_x", -1.0),
                                         ("rho_x2", float("inf")), ("int_limit_r", 0.0),
                                         ("int_limit_x", float("nan"))])
def test_validate_names_the_field(field, value):
    cfg = PIDConfig(**{field: value})
    with pytest.raises(ValueError, match=rf"^pid\.{field}="):
        cfg.validate()
    with pytest.raises(ValueError, match=rf"^pid\.{field}="):
        load_config({"pid": {field: value}})


def test_constructor_rejects_bad_dt():
    with pytest.raises(ValueError, match="control_dt"):
        PIDSupervisor(control_dt=0.0)


def test_quantize_rounds_half_away_from_zero():
    a = torch.tensor([0.05, -0.05, 0.149, -0.15, 0.96, -1.0, 0.0])
    torch.testing.assert_close(quantize(a), torch.tensor([0.1, -0.1, 0.1, -0.2, 1.0, -1.0, 0.0]))


# --- TorchRL integration -----------------------------------------------------------------------
def test_check_env_specs_with_primer():
    pid = PIDSupervisor(out_key="action")
    env = paper_env(pid)
    check_env_specs(env)
    td = env.reset()
    assert td["pid_state"].shape == (4, 5) and (td["pid_state"] == 0).all()


def test_partial_reset_zeroes_only_masked_state():
    pid = PIDSupervisor(out_key="action")
    env = paper_env(pid)
    td = env.reset()
    for _ in range(3):
        td = step_mdp(env.step(pid(td)))
    before = td["pid_state"].clone()
    assert (before[:, 4] == 1).all() and (before[:, :4] != 0).any(-1).all()
    mask = torch.tensor([True, False, True, False])
    td["_reset"] = mask[:, None]
    td = env.reset(td)
    assert (td["pid_state"][mask] == 0).all()
    torch.testing.assert_close(td["pid_state"][~mask], before[~mask])
    # First step after the reset: no derivative for the reset vehicles (has_prev = 0).
    pid(td)
    assert (td["next", "pid_state"][:, 4] == 1).all()


def test_first_step_has_no_derivative():
    cfg = PIDConfig(p_r=0.0, i_r=0.0, d_r=5.0, p_x=0.0, i_x=0.0, d_x=5.0)
    td = act(PIDSupervisor(cfg), [target(0.9, 0.2)])
    torch.testing.assert_close(td["pid_action"], torch.zeros(1, 2))


# --- the key test: default gains reach and hold from the paper's four starts ---------------------
def test_default_pid_reaches_and_holds_from_paper_starts():
    from buv.envs import EnvConfig
    from buv.evaluation import fixed_starts, run

    pid = PIDSupervisor(out_key="action")
    _, m = run(pid, fixed_starts(EnvConfig()), 4, seed=0, transforms=[pid.make_primer()])
    assert not m["lost"].any(), "an episode lost the target"
    for k, (x, y) in enumerate(PAPER_STARTS):
        assert m["reached"][k] and m["control_steps"][k] < 200, f"start ({x}, {y}) mm"
        assert m["hold_fraction"][k] >= 0.95, f"start ({x}, {y}) mm: hold {m['hold_fraction'][k]:.3f}"
    assert m["success"].all()
    # The tuner's batched evaluator gives buv.evaluation's numbers (the same definitions).
    ev = evaluate(torch.tensor([PIDConfig().gains()]))
    assert bool(ev.valid[0])
    torch.testing.assert_close(ev.steps[0], m["control_steps"])
    torch.testing.assert_close(ev.hold[0], m["hold_fraction"])


def test_tuner_marks_a_bad_gain_set_invalid():
    ev = evaluate(torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], PIDConfig().gains()]), max_steps=60)
    assert ev.valid.tolist() == [False, True]
    assert torch.isinf(ev.steps[0]).all() and (ev.hold[0] == 0).all()
