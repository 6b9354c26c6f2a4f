"""What users actually do, through each public entry point: the training command (concurrent
sweeps, resume paths however spelled, damaged run dirs, signals and failed writes at each phase,
impossible tasks, machines without what the config asks), ``buv.load_policy``, the gymnasium env,
``make_env``, ``buv-export``, ``examples/deploy.py`` and ``buv.report``, fed wrong types, shapes,
dtypes, ranges, NaN/inf and missing or damaged files. Each gets a clear error naming the value
and what is allowed, or works; nothing a refused command does touches another run's files."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_train_e2e import TINY, ok, run_train

QUIET = [*TINY, "logger=csv", "eval.pid_baseline=false"]
LONG = [*QUIET, "total_frames=100000"]


def refused(proc, *messages: str, code: int = 2) -> str:
    """``proc`` exited ``code`` without a traceback, printing each message exactly once."""
    err = proc.stderr if isinstance(proc.stderr, str) else ""
    assert proc.returncode == code, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    for m in messages:
        assert err.count(m) == 1, (m, err[-3000:])
    return err


def snapshot(root: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
            and p.name not in ("train.log", ".lock", ".sweep.lock")}


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """One tiny finished run (192 frames: best.pt and last.pt), copied by each test that alters it."""
    run_dir = tmp_path_factory.mktemp("trained") / "run"
    ok(run_train(*QUIET, f"hydra.run.dir={run_dir}"))
    return run_dir


def copy_run(trained: Path, dest: Path) -> Path:
    shutil.copytree(trained, dest)
    return dest


def test_start_ranges_the_camera_cannot_see_are_refused_and_the_defaults_are_not(tmp_path):
    import buv
    from buv.validation import ConfigError

    buv.make_env(1)
    buv.make_env(1, **{"task.start.mode": "fixed"})  # the paper's four starts
    with pytest.raises(ConfigError, match=r"task.start.fixed_mm=\[\[-500.0, 0.0\]\] is not allowed"):
        buv.make_env(1, **{"task.start.mode": "fixed", "task.start.fixed_mm": [[-500.0, 0.0]]})
    with pytest.raises(ConfigError, match=r"x in \[-1.0, -0.5\] m.*none of these does"):
        buv.make_env(1, **{"task.start.x_min": -1.0, "task.start.x_max": -0.5})


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-2.0, 2.0), y=st.floats(-2.0, 2.0), heading=st.floats(-4.0, 4.0))
def test_a_fixed_start_is_accepted_exactly_when_its_first_observation_sees_the_target(x, y, heading):
    import buv
    from buv.validation import ConfigError

    kw = {"task.start.mode": "fixed", "task.start.fixed_mm": [[1000 * x, 1000 * y]],
          "task.start.heading": heading}
    try:
        env = buv.make_env(1, **kw)
    except ConfigError as err:
        assert "every fixed start must see the target" in str(err)
        return
    assert bool(env.reset()["in_view"].all())


# --- the gymnasium env and make_env -----------------------------------------------------------
@pytest.fixture(scope="module")
def gym_env():
    from buv.envs.gym_env import BUVTrackingGymEnv

    env = BUVTrackingGymEnv()
    env.reset(seed=0)
    return env


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shape=st.lists(st.integers(0, 3), max_size=3).filter(lambda s: tuple(s) != (2,)))
def test_gym_actions_of_any_other_shape_raise_value_error(gym_env, shape):
    with pytest.raises(ValueError, match=r"action of shape .* is not allowed: the action must have shape \(2,\)"):
        gym_env.step(np.zeros(shape, dtype=np.float32))


@pytest.mark.parametrize("action", [0.5, np.zeros(3), [[0.1, 0.2]], "ab", [np.nan, 0.0], [0.0, -np.inf],
                                    None])
def test_gym_bad_actions_raise_value_error_and_leave_the_env_steppable(gym_env, action):
    with pytest.raises(ValueError, match="is not allowed"):
        gym_env.step(action)
    obs, reward, *_ = gym_env.step(np.array([0.2, -0.2]))  # the env goes on: its state untouched
    assert np.isfinite(obs).all() and math.isfinite(reward)


@pytest.mark.parametrize(("args", "kwargs", "message"), [
    ((0,), {}, "num_envs=0 is not allowed"),
    (("4",), {}, "num_envs='4' is not allowed"),
    ((1,), {"task.max_stepz": 3}, "max_stepz"),
    ((1,), {"task.tolerance_mm": float("nan")}, "task.tolerance_mm=nan is not allowed"),
    ((1,), {"task.max_steps": -1}, "task.max_steps=-1 is not allowed"),
])
def test_make_env_refuses_bad_arguments_by_name(args, kwargs, message):
    import buv

    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        buv.make_env(*args, **kwargs)


