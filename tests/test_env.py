"""The batched TorchRL env: specs, resets, seeding, termination, bad input."""

import math
from functools import partial

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

import buv
from buv.envs import BUVTrackingEnv, StartConfig, TaskConfig
from buv.sim import SimConfig, VehicleParams

FIXED = TaskConfig(start=StartConfig(mode="fixed"))


def test_check_env_specs_raw_env():
    check_env_specs(BUVTrackingEnv(num_envs=3, seed=0))


def test_check_env_specs_with_every_transform_composed():
    env = buv.make_env(5, seed=0, shaping={"gompertz": True}, disturbance={
        "state": {"enabled": True, "prob": 0.5},
        "control": {"enabled": True, "prob": 0.5},
        "push": {"enabled": True, "prob": 0.5},
    })
    check_env_specs(env)
    names = [type(t).__name__ for t in env.transform]
    for expected in ("TrackingReward", "TrackingMetrics", "StateDisturbance", "TrackingState",
                     "RandomPush", "ControlDisturbance", "GompertzShaping", "RewardSum"):
        assert expected in names


def test_paper_starts_put_the_target_where_the_paper_says():
    env = BUVTrackingEnv(task=FIXED, num_envs=4, seed=0)
    td = env.reset()
    mm = td["target_body"][:, :2] * 1000
    torch.testing.assert_close(mm, torch.tensor([[300., 200.], [300., -200.], [800., 200.], [800., -200.]]),
                               atol=1e-3, rtol=0)
    assert td["in_view"].all()
    assert not td["in_tolerance"].any()


def test_random_starts_always_see_the_target():
    env = BUVTrackingEnv(num_envs=2048, seed=3)
    assert env.reset()["in_view"].all()


def test_partial_reset_leaves_other_vehicles_untouched():
    env = buv.make_env(6, seed=0)
    td = env.reset()
    for _ in range(10):
        td = env.step(td.set("action", torch.full((6, 2), 0.8)))
        td = td["next"]
    before = td.clone()
    mask = torch.tensor([True, False, True, False, False, False])[:, None]
    reset = env.reset(td.clone().set("_reset", mask))
    keep = ~mask[:, 0]
    for key in ("vehicle_pose", "vehicle_velocity", "fin_frequency", "step_count",
                "steps_in_tolerance", "episode_reward", "observation"):
        torch.testing.assert_close(reset[key][keep], before[key][keep], msg=key)
    assert (reset["step_count"][mask[:, 0]] == 0).all()
    assert (reset["vehicle_velocity"][mask[:, 0]] == 0).all()
    assert (reset["episode_reward"][mask[:, 0]] == 0).all()
    # the env-held state is masked too: the next step continues the un-reset vehicles
    nxt = env.step(reset.set("action", torch.zeros(6, 2)))["next"]
    assert (nxt["step_count"][keep] == before["step_count"][keep] + 1).all()
    assert (nxt["step_count"][mask[:, 0]] == 1).all()


def _rollout(seed):
    env = buv.make_env(4, seed=seed, task={"target": {"kind": "random_walk"}}, disturbance={
        "state": {"enabled": True, "prob": 0.3}, "control": {"enabled": True, "prob": 0.3},
        "push": {"enabled": True, "prob": 0.3}})
    torch.manual_seed(123)  # rand_action draws from the global generator
    return env.rollout(60, break_when_any_done=False)


def test_same_seed_gives_the_same_rollout():
    a, b = _rollout(7), _rollout(7)
    for key in ("observation", "vehicle_pose", "fin_command", "target_world"):
        torch.testing.assert_close(a["next", key], b["next", key])
    torch.testing.assert_close(a["next", "reward"], b["next", "reward"])
    c = _rollout(8)
    assert not torch.equal(a["next", "vehicle_pose"], c["next", "vehicle_pose"])


def test_losing_the_target_terminates_after_lost_time():
    task = TaskConfig(start=StartConfig(mode="fixed"), lost_time=1.0)
    env = BUVTrackingEnv(task=task, num_envs=1, seed=0)
    td = env.reset()
    steps = 0
    while True:  # spin in place: the target leaves the view and stays out for > 1 s
        td = env.step(td.set("action", torch.tensor([[1.0, -1.0]])))["next"]
        steps += 1
        if td["done"].any():
            break
        assert steps < 200
    assert td["terminated"].all() and not td["truncated"].any()
    assert td["time_out_of_view"].item() > 1.0
    assert not td["in_view"].any()


def test_truncates_at_the_step_limit():
    env = buv.make_env(2, seed=0, task={"max_steps": 7})
    td = env.rollout(7, policy=lambda td: td.set("action", torch.zeros(2, 2)))
    assert td.shape == (2, 7)
    assert td["next", "truncated"][:, -1].all()
    assert not td["next", "truncated"][:, :-1].any()


def test_actions_outside_the_range_are_clipped():
    env = BUVTrackingEnv(num_envs=2, seed=0)
    td = env.reset()
    nxt = env.step(td.set("action", torch.tensor([[3.0, -7.0], [0.5, -0.25]])))["next"]
    torch.testing.assert_close(nxt["fin_command"], torch.tensor([[1.0, -1.0], [0.5, -0.25]]))


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_nan_or_inf_action_is_a_clear_error(bad):
    env = BUVTrackingEnv(num_envs=3, seed=0)
    td = env.reset()
    action = torch.zeros(3, 2)
    action[1, 0] = bad
    with pytest.raises(ValueError, match=r"NaN or inf for vehicles \[1\]"):
        env.step(td.set("action", action))


def test_wrong_action_shape_is_a_clear_error():
    env = BUVTrackingEnv(num_envs=3, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"expected \(3, 2\)"):
        env._step(TensorDict({"action": torch.zeros(3, 3)}, [3]))


@pytest.mark.parametrize("kwargs, field", [
    ({"sim": SimConfig(physics_dt=0.0)}, "sim.physics_dt"),
    ({"sim": SimConfig(control_dt=-0.25)}, "sim.control_dt"),
    ({"sim": SimConfig(vehicle=VehicleParams(mass=-8.0))}, "sim.vehicle.mass"),
    ({"sim": SimConfig(vehicle=VehicleParams(mass=0.0))}, "sim.vehicle.mass"),
    ({"task": TaskConfig(max_steps=0)}, "task.max_steps"),
    ({"task": TaskConfig(max_steps=-5)}, "task.max_steps"),
    ({"num_envs": 0}, "num_envs"),
    ({"num_envs": -2}, "num_envs"),
])
def test_bad_config_is_a_value_error_naming_the_field(kwargs, field):
    build = BUVTrackingEnv if "num_envs" in kwargs else partial(buv.make_env, 1)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")) as err:
        build(**kwargs)
    assert f"{field}=" in str(err.value) and f"{field} must be" in str(err.value)


def test_make_env_rejects_unknown_keys_and_bad_values():
    with pytest.raises(ValueError, match="max_stepz"):
        buv.make_env(1, task={"max_stepz": 3})
    with pytest.raises(ValueError, match="task.max_steps"):
        buv.make_env(1, **{"task.max_steps": 0})
    with pytest.raises(ValueError, match="task.target.kind"):
        buv.make_env(1, task__target__kind="spiral")


def test_heading_wraps_and_speeds_stay_physical():
    env = BUVTrackingEnv(num_envs=64, seed=0, task=TaskConfig(lost_time=1e6, max_steps=400))
    torch.manual_seed(0)
    td = env.rollout(400, break_when_any_done=False)
    psi = td["next", "vehicle_pose"][..., 2]
    assert psi.abs().max() <= math.pi + 1e-5
    assert td["next", "vehicle_velocity"][..., 0].abs().max() < 0.2


def test_nested_and_dotted_overrides_merge():
    env = buv.make_env(1, task={"max_steps": 9}, **{"task.lost_time": 0.5, "task.start.mode": "fixed"})
    ec = env.env_config
    assert (ec.task.max_steps, ec.task.lost_time, ec.task.start.mode) == (9, 0.5, "fixed")


def test_partial_reset_merge_is_torchrls_generic_merge():
    """make_env's lean merge of reset rows gives what TorchRL's ``TensorDict.where(pad=0)`` merge
    gives, with entries only one side has and a nested tensordict."""
    from torchrl.envs.utils import _update_during_reset

    from buv.envs.factory import merge_reset_rows

    n, g = 6, torch.Generator().manual_seed(0)

    def td(*keys):
        out = TensorDict({k: torch.randn(n, 3, generator=g) for k in keys}, [n])
        out["count"] = torch.randint(0, 9, (n, 1), generator=g)
        out["nested"] = TensorDict({"x": torch.randn(n, 1, generator=g)}, [n])
        return out

    running, fresh = td("a", "only_running"), td("a", "only_reset")
    reset = torch.tensor([True, False, False, True, False, False])
    want = _update_during_reset(fresh.clone(), running.clone().set("_reset", reset[:, None]),
                                ["_reset"])
    got = merge_reset_rows(running.clone(), fresh.clone(), reset)
    assert set(got.keys(True, True)) == set(want.keys(True, True))
    for key in want.keys(True, True):
        torch.testing.assert_close(got[key], want[key], rtol=0, atol=0, msg=str(key))


def test_random_starts_from_the_pool_see_the_target_and_follow_the_seed():
    def starts(seed):
        env = BUVTrackingEnv(num_envs=8, seed=seed)
        env.reset()
        poses = []
        for i in range(200):  # partial resets of one vehicle each: 200 > the pool of 2 N
            mask = torch.zeros(8, 1, dtype=torch.bool)
            mask[i % 8] = True
            td = env.reset(TensorDict({"_reset": mask}, [8]))
            assert td["in_view"][i % 8].all()
            poses.append(td["vehicle_pose"][i % 8])
        return torch.stack(poses)

    a = starts(1)
    torch.testing.assert_close(a, starts(1), rtol=0, atol=0)
    assert not torch.equal(a, starts(2))
    assert a.unique(dim=0).shape[0] == a.shape[0]  # no start handed out twice


def _collect(env, steps=40, seed=7):
    """The collector's use of an env: random actions, ``step_and_maybe_reset``, partial resets as
    episodes end (``max_steps`` is short so that they do)."""
    g = torch.Generator().manual_seed(seed)
    td, out = env.reset(), []
    for _ in range(steps):
        td.set("action", torch.rand(*env.batch_size, 2, generator=g) * 2 - 1)
        step, td = env.step_and_maybe_reset(td)
        out.append(step.clone())
    return torch.stack(out, 1)


FUSE_CASES = [
    {},  # the default stack: everything fuses
    {"observation": {"history": 3, "previous_action": True}},
    {"disturbance": {"state": {"enabled": True, "prob": 0.5},
                     "push": {"enabled": True, "prob": 0.5}}},  # fuses up to the disturbance
    {"shaping": {"gompertz": True}, "target": "random_walk"},
]


@pytest.mark.parametrize("case", FUSE_CASES, ids=["default", "history", "disturbed", "shaped"])
def test_fused_step_is_bitwise_the_transforms_one(case):
    """make_env's fused MDP pass gives, bit for bit, what each transform's TorchRL call gives
    (``fused=False``), through steps and partial resets, with a PID primer appended."""
    from buv.control import PIDConfig, make_pid
    from buv.envs import env_config

    case = dict(case)
    kind = case.pop("target", "static")
    ec = env_config(task={"max_steps": 7, "target": {"kind": kind}}, **case)
    runs = []
    for fused in (True, False):
        pid = make_pid(PIDConfig(), ec.sim, ec.task)
        env = buv.make_env(5, cfg=ec, seed=3, fused=fused, transforms=[pid.make_primer()])
        assert (env._fused is not None) is fused
        runs.append(_collect(env))
    a, b = runs
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    assert a["next", "done"].any()
    for key in a.keys(True, True):
        assert torch.equal(a[key], b[key]), key


def _reset_some(env, mask, steps=3, seed=5):
    """A few random steps, then ``maybe_reset`` with ``mask`` [N] marked done: the running
    entries before and the tensordict it returns."""
    g = torch.Generator().manual_seed(seed)
    td = env.reset()
    for _ in range(steps):
        td.set("action", torch.rand(*env.batch_size, 2, generator=g) * 2 - 1)
        _, td = env.step_and_maybe_reset(td)
    before = td.clone()
    return before, env.maybe_reset(td.set("done", mask[:, None].clone()))


PARTIAL = torch.tensor([True, False, False, True, False])


def test_partial_reset_in_one_call_is_torchrls_reset_and_merge(monkeypatch):
    """``maybe_reset`` of the fused env (the new rows computed and merged in the base env's
    reset call) gives, bit for bit, TorchRL's ``reset`` then merge (``fused=False``), and the
    episodes after it too."""
    from buv.envs.tracking import BUVTrackingEnv

    merged = []
    reset_entries = BUVTrackingEnv.reset_entries

    def spy(self, mask, post=False, prev=None):
        merged.append(prev is not None)
        return reset_entries(self, mask, post, prev)

    monkeypatch.setattr(BUVTrackingEnv, "reset_entries", spy)
    ec = {"task": {"max_steps": 7}}
    runs, counts = [], []
    for fused in (True, False):
        env = buv.make_env(5, seed=3, fused=fused, **ec)
        merged.clear()
        before, after = _reset_some(env, PARTIAL)
        assert set(after.keys()) == set(before.keys()) - {"_reset"}
        # On from there: vehicles 0 and 3 now end 3 steps after the others, so partial resets
        # follow.
        g, td, steps = torch.Generator().manual_seed(9), after.clone(), []
        for _ in range(12):
            td.set("action", torch.rand(5, 2, generator=g) * 2 - 1)
            step, td = env.step_and_maybe_reset(td)
            steps.append(step.clone())
        runs.append((after, torch.stack(steps, 1)))
        counts.append(merged.count(True))
    assert counts[0] >= 2 and counts[1] == 0, counts  # the fused env's partial resets, only it
    (a, a_next), (b, b_next) = runs
    for x, y in ((a, b), (a_next, b_next)):
        assert set(x.keys(True, True)) == set(y.keys(True, True))
        for key in x.keys(True, True):
            assert torch.equal(x[key], y[key]), key
    assert (a["action"][PARTIAL] == 0).all() and (a["step_count"][PARTIAL] == 0).all()


def test_a_transform_appended_after_make_env_runs_in_the_fused_step():
    """The fused step rebuilds itself when the transforms change: an appended transform runs."""
    from torchrl.envs import RewardScaling

    env = buv.make_env(3, seed=0)
    env.append_transform(RewardScaling(loc=0.0, scale=2.0, in_keys=["reward"],
                                       out_keys=["scaled"]))
    out = env.rollout(4, break_when_any_done=False)
    torch.testing.assert_close(out["next", "scaled"], 2.0 * out["next", "reward"], rtol=0, atol=0)
    assert env._fused is not None and len(env._suffix) == 1


def test_fused_step_keeps_torchrls_generic_path_for_presets():
    """A step whose input carries a ``"next"`` preset takes TorchRL's path: the preset's entries
    that the step does not compute are kept, as without fusion."""
    outs = []
    for fused in (True, False):
        env = buv.make_env(3, seed=0, fused=fused)
        td = env.reset().set("action", torch.zeros(3, 2))
        td["next"] = TensorDict({"extra": torch.full((3, 1), 7.0)}, [3])
        outs.append(env.step(td))
    assert (outs[0]["next", "extra"] == 7.0).all()
    for key in outs[1].keys(True, True):
        assert torch.equal(outs[0][key], outs[1][key]), key


def test_compiled_fused_step_matches_the_eager_env():
    """``sim.compile``: the physics, the observation and the fused transforms under
    torch.compile give the eager env's rollout to float tolerance (inductor's kernels round
    differently, so not bitwise) and the same flags. One RK4 substep per control step
    (``control_dt = physics_dt``): the physics graph unrolls the substeps, and compiling five of
    them took a third of this test's time."""
    ec = {"task": {"max_steps": 6}}
    sim = {"control_dt": 0.05}
    eager_env = buv.make_env(5, seed=1, fused=False, sim=sim, **ec)
    compiled_env = buv.make_env(5, seed=1, sim={**sim, "compile": True}, **ec)
    eager, compiled = _collect(eager_env, steps=15), _collect(compiled_env, steps=15)
    # A partial reset: the compiled reset computes the new rows and merges them in one graph.
    (_, eager_reset), (before, compiled_reset) = (_reset_some(e, PARTIAL)
                                                  for e in (eager_env, compiled_env))
    for key in before.keys():
        assert torch.equal(compiled_reset[key][~PARTIAL], before[key][~PARTIAL]), key
    for got, want in ((compiled, eager), (compiled_reset, eager_reset)):
        for key in want.keys(True, True):
            if want[key].dtype.is_floating_point:
                torch.testing.assert_close(got[key], want[key], rtol=1e-4, atol=1e-4,
                                           msg=str(key))
            else:
                assert torch.equal(got[key], want[key]), key
