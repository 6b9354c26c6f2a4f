"""One validation helper, one message, full keys; the plant's RK4 stability checked up front."""

from __future__ import annotations

import math
import re

import pytest
import torch

import buv
from buv.config import load_config
from buv.sim import BUVSimulator, SimConfig, TargetConfig, VehicleParams
from buv.sim.stability import RK4_REAL_LIMIT, stiffest_rates
from buv.validation import ConfigError, check, choice, integer, number, positive


def _msg(key, value, allowed):
    return f"{key}={value!r} is not allowed: {key} must be {allowed}"


def test_one_message_format():
    cases = [
        (lambda: check("a.b", 3, False, "odd"), _msg("a.b", 3, "odd")),
        (lambda: integer("a.n", 0, 1), _msg("a.n", 0, "an integer >= 1")),
        (lambda: integer("a.n", True, 0), _msg("a.n", True, "an integer >= 0")),
        (lambda: number("a.x", math.inf, 0), _msg("a.x", math.inf, "a finite number >= 0")),
        (lambda: number("a.x", 0.0, 0, 1, lo_open=True), _msg("a.x", 0.0, "a finite number in (0, 1]")),
        (lambda: positive("a.t", -1, unit="[s]"), _msg("a.t", -1, "a finite number > 0 [s]")),
        (lambda: choice("a.k", "x", ("p", "q")), _msg("a.k", "x", "one of ('p', 'q')")),
    ]
    for call, want in cases:
        with pytest.raises(ConfigError) as err:
            call()
        assert str(err.value) == want
    number("a.x", None, 0, none=True)
    positive("a.t", 2)


@pytest.mark.parametrize(("override", "key"), [
    ({"target_update": {"fa": 0}}, "target_update.fa"),
    ({"target_update": {"tau": 2.0}}, "target_update.tau"),
    ({"env": {"sim": {"vehicle": {"mass": -1.0}}}}, "env.sim.vehicle.mass"),
    ({"env": {"task": {"target": {"speed": math.inf}}}}, "env.task.target.speed"),
    ({"env": {"disturbance": {"state": {"std_mm": math.inf}}}}, "env.disturbance.state.std_mm"),
    ({"replay": {"beta": 1.5}}, "replay.beta"),
    ({"collector": {"utd_ratio": 0.0}}, "collector.utd_ratio"),
    ({"supervision": {"pro0": 2.0}}, "supervision.pro0"),
    ({"model": {"critic_embed": 0}}, "model.critic_embed"),
])
def test_training_config_messages_name_the_full_key(override, key):
    with pytest.raises(ConfigError) as err:
        load_config(override)
    assert str(err.value).startswith(f"{key}=") and f": {key} must be " in str(err.value)


def test_make_env_names_its_own_keyword_keys():
    with pytest.raises(ConfigError, match=r"^task\.target\.speed=inf is not allowed"):
        buv.make_env(1, task={"target": {"speed": math.inf}})


# --- physical validity: the probes fail before anything runs ---------------------------------
@pytest.mark.parametrize(("overrides", "key"), [
    ({"sim": {"randomization": {"enabled": True, "fin_lag_min": 0.01}}}, "sim.randomization.fin_lag_min"),
    ({"sim": {"vehicle": {"fin_lag": 0.01}}}, "sim.vehicle.fin_lag"),
    ({"sim": {"physics_dt": 2.0, "control_dt": 2.0}}, "sim.vehicle.fin_lag"),
    ({"sim": {"vehicle": {"k_a": 1e3}}}, "sim.physics_dt"),
    ({"disturbance": {"push": {"enabled": True, "force": 1e4}}}, "sim.physics_dt"),
    ({"disturbance": {"state": {"enabled": True, "std_mm": math.inf}}}, "disturbance.state.std_mm"),
    ({"task": {"target": {"speed": math.inf}}}, "task.target.speed"),
    ({"sim": {"control_dt": 0.26}}, "sim.control_dt"),
])
def test_physically_impossible_env_is_refused(overrides, key):
    with pytest.raises(ConfigError, match="^" + re.escape(key) + "=") as err:
        buv.make_env(512, **overrides)
    if key == "sim.physics_dt":
        assert "stable" in str(err.value) and "disturbance.push.force" in str(err.value)


def _finite_after(sim: SimConfig, steps: int = 400) -> bool:
    s = BUVSimulator(sim, TargetConfig(), 4)
    s.reset(torch.ones(4, dtype=torch.bool), torch.zeros(4, 3))
    cmd = torch.tensor([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [0.5, 1.0]])
    for _ in range(steps):
        s.step(cmd)
    return bool(torch.isfinite(s.state).all())


@pytest.mark.parametrize("frac", [0.95, 1.05])
def test_fin_lag_bound_is_the_rk4_limit(frac):
    """Just inside the derived bound the plant integrates; just outside it blows up (and is refused)."""
    h = SimConfig().physics_dt
    sim = SimConfig(vehicle=VehicleParams(fin_lag=h / (RK4_REAL_LIMIT * frac)))
    assert _finite_after(sim) == (frac < 1)
    if frac > 1:
        with pytest.raises(ConfigError, match="sim.vehicle.fin_lag"):
            sim.validate()
    else:
        sim.validate()


@pytest.mark.parametrize("frac", [0.9, 1.1])
def test_surge_damping_bound_is_the_rk4_limit(frac):
    h = SimConfig().physics_dt
    base = stiffest_rates(SimConfig())["surge"]
    m11 = VehicleParams().mass - VehicleParams().x_udot
    sim = SimConfig(vehicle=VehicleParams(k_a=(frac * RK4_REAL_LIMIT / h - base) * m11 / 2))
    assert stiffest_rates(sim)["surge"] * h == pytest.approx(frac * RK4_REAL_LIMIT)
    assert _finite_after(sim) == (frac < 1)
    if frac > 1:
        with pytest.raises(ConfigError, match="sim.physics_dt"):
            sim.validate()


def test_randomisation_ranges_enter_the_bound():
    sim = SimConfig(physics_dt=0.05, control_dt=0.25)
    sim.randomization.enabled = True
    on = stiffest_rates(sim)
    sim.randomization.enabled = False
    off = stiffest_rates(sim)
    assert on["fin"] == pytest.approx(1 / sim.randomization.fin_lag_min)
    assert on["surge"] > off["surge"] and on["yaw"] > off["yaw"]


def test_env_raises_on_a_non_finite_plant_naming_vehicle_step_and_values():
    """A plant built around the validation (a direct BUVTrackingEnv) still never emits NaN."""
    from tensordict import TensorDict

    from buv.envs import BUVTrackingEnv
    from buv.envs.tracking import NonFiniteStateError

    env = BUVTrackingEnv(sim=SimConfig(vehicle=VehicleParams(fin_lag=0.012)), num_envs=3, seed=0)
    td = env.reset()
    with pytest.raises(NonFiniteStateError) as err:
        for _ in range(50):
            td = env.step(td.update(TensorDict({"action": torch.ones(3, 2)}, [3])))["next"]
            assert torch.isfinite(td["vehicle_velocity"]).all()
    msg = str(err.value)
    assert "vehicles [0, 1, 2]" in msg and "episode step" in msg and "fin lag is 0.012" in msg
    assert "physics_dt=0.05" in msg
