"""Evaluation-only studies (``buv.experiments.studies``, ``.table3``, ``.gompertz``): the filtered-
derivative PID, the every-step disturbance schedule, the smoothness metrics, a tiny study end to
end on checkpoints made by the real train command, the table rebuilt from episodes.csv alone, and
bad input."""

from __future__ import annotations

import csv
import gzip
import json
import math
import re

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from buv import evaluation, make_env
from buv.control import PIDConfig, PIDSupervisor
from buv.control.pid import FILTERED_STATE_DIM, STATE_DIM
from buv.evaluation import REVERSAL_DEADBAND, command_smoothness
from buv.experiments import gompertz, table3
from buv.experiments.studies import (
    EPISODES_FILE,
    EPISODES_GZ,
    STUDY_FILE,
    TABLE_FILE,
    Condition,
    StudyError,
    load_policies,
    paired_bootstrap,
    report_study,
    run_study,
)
from buv.report.cli import main as report_main
from buv.seeding import RunSeeds


@pytest.fixture(scope="module")
def sweep(tiny_sweep) -> list[str]:
    """Two tiny PID-supervised policies (seeds 0 and 1, 512 frames): jobs 0 and 2 of the shared
    sweep made by ``python -m buv.train -m`` (conftest's ``tiny_sweep``)."""
    return [str(tiny_sweep / "0"), str(tiny_sweep / "2")]


# --- the filtered-derivative PID -------------------------------------------------------------------
def _d_only(d_filter: float) -> PIDSupervisor:
    """Only the yaw derivative term (small gain: no clipping), so the action is D * derivative."""
    return PIDSupervisor(PIDConfig(p_r=0.0, i_r=0.0, d_r=0.01, p_x=0.0, i_x=0.0, d_x=0.0,
                                   d_filter=d_filter), control_dt=0.25)


def _drive(pid: PIDSupervisor, bearings: torch.Tensor) -> torch.Tensor:
    """The actions [T, 2] of ``pid`` on a sequence of bearings [T] (target at range 0.4 m)."""
    state, out = None, []
    for b in bearings:
        row = torch.tensor([[0.4 * math.cos(b), 0.4 * math.sin(b), float(b)]])
        td = TensorDict({"target_body": row}, batch_size=[1])
        if state is not None:
            td["pid_state"] = state
        pid(td)
        state = td["next", "pid_state"]
        out.append(td["pid_action"][0])
    return torch.stack(out)


def test_no_filter_is_the_unfiltered_law_and_the_filter_smooths_noise():
    gen = torch.Generator().manual_seed(0)
    noisy = 0.1 + 0.05 * torch.randn(200, generator=gen)  # a noisy bearing [rad]
    raw = _drive(_d_only(0.0), noisy)
    expected = torch.cat((torch.zeros(1), 0.01 * (noisy[1:] - noisy[:-1]) / 0.25))
    torch.testing.assert_close(raw[:, 0], expected, rtol=0, atol=1e-7)  # d(dpsi)/dt unfiltered
    default = PIDSupervisor(PIDConfig(), control_dt=0.25)
    explicit = PIDSupervisor(PIDConfig(d_filter=0.0), control_dt=0.25)
    assert torch.equal(_drive(default, noisy), _drive(explicit, noisy))
    assert default.state_dim == STATE_DIM == 5  # the layout earlier checkpoints carry
    assert _d_only(0.5).state_dim == FILTERED_STATE_DIM
    filtered = _drive(_d_only(0.5), noisy)
    assert filtered[:, 0].std() < 0.6 * raw[:, 0].std()  # theory: sqrt(0.2) = 0.45 of it
    ramp = torch.linspace(0.0, 1.0, 200)  # a constant derivative: the filter converges to it
    torch.testing.assert_close(_drive(_d_only(0.5), ramp)[-1], _drive(_d_only(0.0), ramp)[-1])


def test_d_filter_must_be_non_negative():
    with pytest.raises(ValueError, match=r"^pid\.d_filter="):
        PIDConfig(d_filter=-0.1).validate()


# --- the every-step schedule -----------------------------------------------------------------------
@pytest.mark.parametrize("kind,std", [("state", {"std_mm": 50.0}), ("control", {"std": 0.5})])
def test_every_step_schedule_is_active_on_every_step(kind, std):
    p, dur = table3.SCHEDULES["every"]
    env = make_env(4, seed=0, disturbance={kind: {"enabled": True, "prob": p, "duration": dur, **std}})
    td = env.rollout(40, break_when_any_done=False)
    flag = td["next", f"{kind}_disturbance_active"]
    assert flag.shape[:2] == (4, 40) and flag.all()
    rare = make_env(4, seed=0, disturbance={kind: {"enabled": True, "prob": 0.05, "duration": 4}})
    assert not rare.rollout(40, break_when_any_done=False)["next", f"{kind}_disturbance_active"].all()


# --- smoothness ------------------------------------------------------------------------------------
def test_smoothness_on_hand_made_commands():
    fin1 = [0.0, 0.5, 0.5, 0.2, 0.2, 1.0]  # increments .5 0 -.3 0 .8: TV 1.6, 2 reversals
    fin2 = [0.0, 0.1, 0.2, 0.3, 0.3, 0.3]  # monotone: TV .3, no reversal
    a = torch.tensor([fin1, fin2]).T
    cmd = torch.stack((a, a.flip(-1)))  # episode 2: the fins swapped, and it ends after 4 steps
    alive = torch.tensor([[1] * 6, [1, 1, 1, 1, 0, 0]]).bool()
    m = command_smoothness(cmd, alive)
    torch.testing.assert_close(m["tv_fin1"], torch.tensor([1.6, 0.3]))
    torch.testing.assert_close(m["tv_fin2"], torch.tensor([0.3, 0.8]))  # 0 .5 .5 .2
    torch.testing.assert_close(m["tv_per_step"], torch.tensor([1.9 / 10, 1.1 / 6]))
    torch.testing.assert_close(m["reversals_per_step"], torch.tensor([2 / 10, 1 / 6]))
    torch.testing.assert_close(m["saturated_fraction"], torch.tensor([1 / 12, 0.0]))


def test_smoothness_deadband_and_a_one_step_episode():
    jitter = torch.tensor([0.3, 0.3 + REVERSAL_DEADBAND / 2, 0.3, 0.3 + REVERSAL_DEADBAND / 2])
    cmd = torch.stack((jitter, -jitter), -1)[None]  # [1, 4, 2]
    m = command_smoothness(cmd, torch.ones(1, 4, dtype=torch.bool))
    assert m["reversals_per_step"].item() == 0.0 and m["tv_per_step"].item() > 0
    one = command_smoothness(torch.ones(1, 3, 2), torch.tensor([[True, False, False]]))
    assert math.isnan(one["tv_per_step"].item()) and one["saturated_fraction"].item() == 1.0


# --- statistics ------------------------------------------------------------------------------------
def test_paired_bootstrap():
    rng = np.random.default_rng(0)
    est, lo, hi = paired_bootstrap(np.full((3, 8), 0.5), rng, 200)
    assert (est, lo, hi) == (0.5, 0.5, 0.5)
    d = np.array([[1.0, np.nan, 3.0], [np.nan, np.nan, 5.0]])
    est, lo, hi = paired_bootstrap(d, rng, 500)
    assert est == 3.0 and 1.0 <= lo <= est <= hi <= 5.0
    assert all(math.isnan(v) for v in paired_bootstrap(np.full((1, 4), np.nan), rng, 10))


# --- a tiny study end to end -----------------------------------------------------------------------
def _tiny_table3(sweep, out, seed=0):
    units = load_policies(sweep)
    conds = table3.grid(["every"], [50.0], [], episodes=1, max_steps=30)
    return run_study("table3", conds, units + table3.pids(table3.D_FILTER, units[0].controller.base_env), out,
                     seed, {"kind": "policy_vs_baselines", "baselines": list(table3.BASELINES),
                            "reference": table3.REFERENCE, "resamples": 200, "bootstrap_seed": seed})


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_tiny_table3_is_reproducible_and_its_table_rebuilds_from_the_csv(sweep, tmp_path):
    table = _tiny_table3(sweep, tmp_path / "a")
    _tiny_table3(sweep, tmp_path / "b")
    a, b = (tmp_path / d / EPISODES_FILE for d in "ab")
    assert a.read_bytes() == b.read_bytes()  # same seed -> the same episodes
    rows = _rows(a)
    assert len(rows) == 2 * 5 * 2  # conditions x (2 policies + 3 PIDs) x 2 starts
    assert {r["controller"] for r in rows} == {"policy", *table3.BASELINES}
    assert {r["policy_seed"] for r in rows if r["controller"] == "policy"} == {"0", "1"}
    every = [r for r in rows if r["condition"] == "state every std 50"]
    assert all(int(r["state_disturbance_steps"]) == int(r["length"]) for r in every)
    for r in rows:  # censoring: no control steps without a reach
        assert (r["reached"] == "True") == (r["control_steps"] != "nan")
    study = json.loads((tmp_path / "a" / STUDY_FILE).read_text())
    assert [c["policy_seed"] for c in study["controllers"]][:2] == [0, 1]
    assert study["controllers"][3]["gains"]["d_filter"] == table3.D_FILTER > 0
    assert study["controllers"][4]["gains"]["d_r"] == 4.0
    assert "wall_time_s" in study and study["conditions"][1]["prob"] == 1.0
    assert study["env_seed"] == RunSeeds(0).seed("episodes")
    assert (tmp_path / "a" / TABLE_FILE).read_text() == table == report_study(tmp_path / "a")
    assert "## Verdict" in table and "never reached" in table and "Undisturbed reference (none;" in table
    # python -m buv.report on a study dir rebuilds table.md from episodes.csv alone
    (tmp_path / "a" / TABLE_FILE).unlink()
    assert report_main([str(tmp_path / "a")]) == 0
    assert (tmp_path / "a" / TABLE_FILE).read_text() == table


def test_every_controller_sees_the_same_disturbance_draws():
    """The study's pairing: two different controllers on envs of the same seed get the same
    event times and the same noise on the observed target position."""
    cond = table3.grid(["p0.25x4"], [50.0], [], episodes=2, max_steps=40)[1]
    noise, flags = [], []
    for unit in table3.pids():
        env_cfg, n = cond.env_config(None)
        policy, transforms = unit.controller.build(env_cfg)
        ep, _ = evaluation.run(policy, env_cfg, n, RunSeeds(0).seed("episodes"), transforms=transforms)
        noise.append(ep.traj["target_body"][..., :2] - ep.true_target_body())
        flags.append(ep.traj["state_disturbance_active"])
    assert flags[0].any() and not flags[0].all()
    assert all(torch.equal(f, flags[0]) for f in flags)
    assert not torch.equal(noise[0], torch.zeros_like(noise[0]))
    for x in noise[1:]:
        torch.testing.assert_close(x, noise[0], rtol=0, atol=1e-5)


def test_tiny_gompertz_treatment(sweep, tmp_path):
    units = load_policies(sweep)
    conds = [Condition("static", "static", gompertz=g, max_steps=30, columns={"start_set": "fixed"})
             for g in (False, True)]
    table = run_study("gompertz", conds, units, tmp_path, 0,
                      {"kind": "treatment", "factor": "gompertz", "keys": ["condition", "gompertz"],
                       "smoothness": True, "resamples": 100})
    rows = _rows(tmp_path / EPISODES_FILE)
    on = [float(r["saturated_fraction"]) for r in rows if r["gompertz"] == "True"]
    assert len(rows) == 2 * 2 * 4 and max(on) == 0.0  # the shaping caps |f| at 0.6
    assert "TV / step" in table and table == report_study(tmp_path)
    assert [c.gompertz for c in gompertz.grid(2, 0)] == [False, True, False, True]
    # compress=True: the same episodes gzipped (same bytes from the same rows), the same table
    for d in ("gz", "gz2"):
        run_study("gompertz", conds, units, tmp_path / d, 0, json.loads(
            (tmp_path / STUDY_FILE).read_text())["comparison"], compress=True)
    gz = tmp_path / "gz" / EPISODES_GZ
    assert not (tmp_path / "gz" / EPISODES_FILE).exists()
    assert gzip.decompress(gz.read_bytes()) == (tmp_path / EPISODES_FILE).read_bytes()
    assert gz.read_bytes() == (tmp_path / "gz2" / EPISODES_GZ).read_bytes()
    def same(t):  # but for the wall time and the file's name
        return re.sub(r"rollouts [0-9.]+ s\. Built from \S+ ", "", t)

    assert same(report_study(tmp_path / "gz")) == same(table)
    assert f"Built from {EPISODES_GZ} " in report_study(tmp_path / "gz")
    (tmp_path / "gz" / EPISODES_FILE).write_bytes(gzip.decompress(gz.read_bytes()))
    with pytest.raises(StudyError, match="both episodes.csv and episodes.csv.gz"):
        report_study(tmp_path / "gz")


def _fake_study(out, success_policy, success_pid):
    """A study dir with hand-written episodes: 2 policy seeds and a PID on 8 paired episodes."""
    out.mkdir()
    rows = []
    for unit, ctl, seed, success in (("policy-s0", "policy", 0, success_policy),
                                     ("policy-s1", "policy", 1, success_policy),
                                     ("pid", "pid", "", success_pid)):
        for i in range(8):
            rows.append({"condition": "c", "controller": ctl, "unit": unit, "policy_seed": seed,
                         "episode": i, "reached": True, "control_steps": 10 + i, "success": success,
                         "lost": False, "gompertz": False, "hold_fraction": 1.0,
                         "cumulative_reward": 10.0 * success + i})
    with (out / EPISODES_FILE).open("w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / STUDY_FILE).write_text(json.dumps({
        "kind": "table3", "seed": 0, "env_seed": 1, "hold_min": 0.95,
        "comparison": {"kind": "policy_vs_baselines", "baselines": ["pid"], "resamples": 200}}))
    return report_study(out)


def test_the_verdict_reads_the_difference(tmp_path):
    worse = _fake_study(tmp_path / "w", True, False)
    assert "| c | pid | +1.00 [+1.00, +1.00] | +10.0 [+10.0, +10.0]" in worse
    assert "reproduced against every PID in: c." in worse
    same = _fake_study(tmp_path / "s", True, True)
    assert "| - |" in same and "Not reproduced against any PID in: c." in same


# --- bad input -------------------------------------------------------------------------------------
def test_bad_input_is_a_clear_error_before_any_work(sweep, tmp_path, capsys):
    out = tmp_path / "out"
    assert table3.main(["--checkpoints", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert "no such run dir or checkpoint file" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert gompertz.main(["--checkpoints", str(tmp_path / "empty"), "--out", str(out)]) == 2
    assert "no checkpoint found" in capsys.readouterr().err
    assert table3.main(["--checkpoints", sweep[0], sweep[0], "--out", str(out)]) == 2
    assert "same training seed" in capsys.readouterr().err
    assert table3.main(["--checkpoints", *sweep, "--out", str(out), "--episodes", "0"]) == 2
    assert not out.exists()  # nothing ran
    with pytest.raises(StudyError, match="not a study dir"):
        report_study(tmp_path)
