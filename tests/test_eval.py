"""``python -m buv.eval`` and ``buv.experiments``: scenarios, the batched rollout, the metrics, the
plots, checkpoint loading (on a tiny sweep made by the real ``python -m buv.train``) and errors."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import torch
from conftest import check_png, run_m

from buv import evaluation
from buv.control import PIDConfig
from buv.eval import EvalError, EvalRunConfig, evaluate, load_eval_config
from buv.evaluation import episode_metrics, summarize
from buv.experiments import (
    SCENARIOS,
    CheckpointLoadError,
    ScenarioError,
    get_scenario,
    load_checkpoint_controller,
    pid_controller,
    resolve_scenarios,
)
from buv.seeding import RunSeeds
from buv.validation import ConfigError


def run_controller(ctl, env_cfg, n: int, seed: int):
    policy, transforms = ctl.build(env_cfg)
    return evaluation.run(policy, env_cfg, n, seed, transforms=transforms)[0]


# --- scenarios -------------------------------------------------------------------------------------
def test_registry_builds_every_scenario():
    for sc in SCENARIOS.values():
        for g in (False, True):
            ec = sc.env_config(None, gompertz=g)
            assert ec.task.start.mode == "fixed"
            assert ec.task.start.fixed_mm == [list(p) for p in sc.starts_mm]
            assert ec.shaping.gompertz is g
            assert ec.task.max_steps == sc.max_steps
    assert get_scenario("perturbed").env_config().sim.randomization.enabled
    sd = get_scenario("state_disturbance").env_config()
    assert sd.disturbance.state.enabled and sd.disturbance.state.std_mm == 50.0
    assert not sd.disturbance.control.enabled and not sd.disturbance.push.enabled
    assert get_scenario("control_disturbance").env_config().disturbance.control.enabled
    assert get_scenario("push").env_config().disturbance.push.enabled
    assert get_scenario("line").env_config().task.target.kind == "line"
    assert get_scenario("random_walk").env_config().task.target.kind == "random_walk"
    assert [s.name for s in resolve_scenarios("all")] == list(SCENARIOS)
    assert [s.name for s in resolve_scenarios("static,push")] == ["static", "push"]


def test_scenario_clears_the_base_configs_disturbances():
    from buv.envs import env_config

    base = env_config(**{"disturbance.push.enabled": True, "task.target.kind": "line"})
    ec = get_scenario("static").env_config(base)
    assert not ec.disturbance.push.enabled and ec.task.target.kind == "static"


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(ScenarioError) as err:
        resolve_scenarios(["static", "nope"])
    msg = str(err.value)
    assert "'nope'" in msg
    for name in SCENARIOS:
        assert name in msg


# --- rollout and metrics ------------------------------------------------------------------------
def test_outcome_definitions_by_hand():
    """reached, control steps, hold (from the reach step on), lost and success from the last
    step's counters, with the censoring of unreached episodes."""
    from tensordict import TensorDict

    last = TensorDict({
        "reached": torch.tensor([[True], [True], [True], [False], [True]]),
        "steps_to_reach": torch.tensor([[20], [20], [200], [-1], [30]]),
        "steps_in_tolerance": torch.tensor([[181], [170], [1], [0], [40]]),
        "step_count": torch.tensor([[200], [200], [200], [200], [80]]),
        "terminated": torch.tensor([[False], [False], [False], [False], [True]]),
    }, batch_size=[5])
    o = evaluation.outcome(last, hold_min=0.95)
    assert o["reached"].tolist() == [True, True, True, False, True]
    assert o["control_steps"][:3].tolist() == [20.0, 20.0, 200.0]
    assert math.isnan(o["control_steps"][3])  # censored, not 0
    torch.testing.assert_close(o["hold_fraction"], torch.tensor([1.0, 170 / 181, 1.0, 0.0, 40 / 51]))
    assert o["lost"].tolist() == [False, False, False, False, True]
    assert o["success"].tolist() == [True, False, True, False, False]
    assert evaluation.outcome(last, hold_min=0.0)["success"].tolist() == [True, True, True, False,
                                                                          False]


def test_wilson_interval_against_the_formula():
    # reference values: statsmodels' proportion_confint(k, n, method="wilson")
    lo, hi = evaluation.wilson_interval(0, 4)
    assert lo == 0.0 and hi == pytest.approx(0.4898908, abs=1e-6)  # z^2 / (n + z^2)
    lo, hi = evaluation.wilson_interval(64, 64)
    assert hi == 1.0 and lo == pytest.approx(0.9433759, abs=1e-6)  # n / (n + z^2)
    lo, hi = evaluation.wilson_interval(30, 60)
    assert (lo, hi) == (pytest.approx(0.3773502, abs=1e-6), pytest.approx(0.6226498, abs=1e-6))
    assert all(math.isnan(v) for v in evaluation.wilson_interval(0, 0))


def test_selection_orders_by_success_then_steps_or_reward():
    def val(success, steps, reward):  # one validation set's metrics; NaN steps = never reached
        steps = torch.tensor(steps)
        return {"success": torch.tensor(success), "reached": ~steps.isnan(), "control_steps": steps,
                "length": torch.full_like(steps, 100.0), "cumulative_reward": torch.tensor(reward)}

    quick = val([True, False], [20.0, 30.0], [150.0, 90.0])  # reaches sooner, collects less
    steady = val([True, False], [22.0, 31.0], [152.0, 96.0])
    never = val([True, False], [20.0, math.nan], [150.0, 20.0])  # counted at its length: 100
    better = val([True, True], [40.0, 40.0], [10.0, 10.0])
    for by in ("steps", "reward"):
        assert evaluation.selection_score(better, by) > evaluation.selection_score(steady, by)
    assert evaluation.selection_score(quick, "steps") == (0.5, -25.0, 120.0)
    assert evaluation.selection_score(quick, "steps") > evaluation.selection_score(steady, "steps")
    assert evaluation.selection_score(quick, "reward") < evaluation.selection_score(steady, "reward")
    assert evaluation.selection_score(never, "steps") == (0.5, -60.0, 85.0)
    with pytest.raises(ValueError, match="by='success'"):
        evaluation.selection_score(quick, "success")


def test_rollout_freezes_finished_episodes_and_counts_the_lost():
    """A spinning policy loses the target: each episode ends at its own step, its records after
    that repeat its last step, and it is lost, unreached and censored."""
    from tensordict.nn import TensorDictModule

    class Spin(torch.nn.Module):
        def forward(self, obs):
            return torch.tensor([1.0, -1.0]).expand(*obs.shape[:-1], 2)

    ec = evaluation.fixed_starts(get_scenario("static").env_config(None))
    ep, m = evaluation.run(TensorDictModule(Spin(), ["observation"], ["action"]), ec, 4, seed=0)
    assert m["lost"].all() and not m["reached"].any() and not m["success"].any()
    assert torch.isnan(m["control_steps"]).all()
    length = m["length"]
    assert (length < 200).all() and ep.traj.batch_size[1] == int(length.max())
    count = ep.traj["step_count"].squeeze(-1)
    for i in range(4):
        assert count[i, int(length[i]) - 1] == length[i]
        assert (count[i, int(length[i]) - 1:] == length[i]).all()  # frozen after the end
    s = summarize(m)
    assert s["reached"] == 0 and math.isnan(s["control_steps"]) and s["lost_episodes"] == 4


def test_random_start_sets_are_in_view_and_seeded():
    ec = evaluation.random_starts(get_scenario("static").env_config(None, max_steps=5))
    pid = pid_controller()
    a = run_controller(pid, ec, 64, seed=RunSeeds(0).seed("test"))
    b = run_controller(pid, ec, 64, seed=RunSeeds(0).seed("test"))
    v = run_controller(pid, ec, 64, seed=RunSeeds(0).seed("validation"))
    assert torch.equal(a.starts_mm, b.starts_mm)
    assert not torch.isclose(a.starts_mm, v.starts_mm).all(-1).any()  # no start shared
    assert a.initial["target_body"][..., 0].gt(0).all()  # in front of the camera
    assert (a.starts_mm[:, 0] >= 200).all() and (a.starts_mm[:, 0] <= 1000).all()


def test_tracking_error_by_hand():
    sc = get_scenario("static")
    ep = run_controller(pid_controller(), sc.env_config(None, max_steps=80), 4, seed=0)
    m = episode_metrics(ep)
    t = ep.traj
    # without a state disturbance the observed target is the true one
    torch.testing.assert_close(ep.true_target_body(), t["target_body"][..., :2], atol=1e-5, rtol=0)
    for i in range(4):
        pose = t["vehicle_pose"][i].double().numpy()
        tw = t["target_world"][i].double().numpy()
        d = tw - pose[:, :2]
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        body = np.stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]), -1)
        err = np.linalg.norm(body - np.array([0.4, 0.0]), axis=-1) * 1000
        first = int(m["control_steps"][i])
        steps = t["step_count"][i].squeeze(-1).numpy()
        settled = err[steps >= first]
        assert m["err_mean_mm"][i].item() == pytest.approx(settled.mean(), rel=1e-4)
        assert m["err_p95_mm"][i].item() == pytest.approx(np.quantile(settled, 0.95), rel=1e-4)
        assert settled.mean() < 15.0  # the PID settles inside the 1.5 cm tolerance
    s = summarize(m)
    pooled = np.concatenate([m["_err_settled"][i][~torch.isnan(m["_err_settled"][i])].numpy()
                             for i in range(4)])
    assert s["err_mean_mm"] == pytest.approx(pooled.mean(), rel=1e-4)
    assert s["episodes"] == 4 and s["success_rate"] == 1.0 and s["lost_episodes"] == 0


def test_disturbances_are_common_random_numbers_and_flagged():
    """Every controller sees the same disturbance events (same seed), and the flags are recorded."""
    sc = get_scenario("state_disturbance")
    ec = sc.env_config(None, max_steps=60)
    weak = pid_controller(PIDConfig(p_r=1.0, d_r=1.0, p_x=5.0, d_x=5.0), label="weak")
    a = run_controller(pid_controller(), ec, 8, seed=3)
    b = run_controller(weak, ec, 8, seed=3)
    fa, fb = a.traj["state_disturbance_active"], b.traj["state_disturbance_active"]
    n = min(fa.shape[1], fb.shape[1])
    assert fa.any()
    assert torch.equal(fa[:, :n], fb[:, :n])
    ma = episode_metrics(a)
    assert (ma["state_disturbance_steps"] > 0).any()
    # the metric's error uses the true target, not the noisy observation
    assert (a.true_target_body() - a.traj["target_body"][..., :2]).abs().max() > 0.01


def test_gompertz_shapes_the_executed_frequencies():
    sc = get_scenario("static")
    ep = run_controller(pid_controller(), sc.env_config(None, gompertz=True, max_steps=40), 4, 0)
    exe = ep.traj["fin_command"]
    raw = ep.traj["action"]
    assert torch.allclose(exe * 10, (exe * 10).round(), atol=1e-4)  # 0.1 precision
    assert exe.abs().max() <= 0.6 + 1e-6 and raw.abs().max() > 0.6
    assert not torch.allclose(exe, raw.clamp(-1, 1))


def test_perturbed_parameters_change_the_outcome():
    sc = get_scenario("perturbed")
    ep = run_controller(pid_controller(), sc.env_config(None, max_steps=60), 8, seed=0)
    r = episode_metrics(ep)["cumulative_reward"]
    assert r[0] != r[4]  # same start, different vehicle parameters


# --- the evaluate() entry point --------------------------------------------------------------------
def test_evaluate_pid_writes_metrics_csv_and_plots(tmp_path):
    cfg = EvalRunConfig(controller="pid", scenarios=["static", "control_disturbance"],
                        gompertz="both", episodes=2, max_steps=60, test_starts=8)
    res = evaluate(cfg, tmp_path)
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data == json.loads(json.dumps(res))
    assert set(data["conditions"]) == {"static", "static-gompertz", "control_disturbance",
                                       "control_disturbance-gompertz"}
    static = data["conditions"]["static"]["starts"]["pid"]
    for key in ("success_rate", "success_low", "success_high", "reached", "control_steps",
                "cumulative_reward", "err_mean_mm", "err_p95_mm", "in_view_fraction",
                "lost_episodes", "per_start"):
        assert key in static
    assert len(static["per_start"]) == 4
    test = data["conditions"]["static"]["test"]["pid"]
    assert test["episodes"] == 8 and 0 <= test["success_low"] <= test["success_rate"]
    with (tmp_path / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    # per shaping: static 4 starts x 2, control 2 x 2, and 8 test starts per condition
    assert len(rows) == 2 * (4 * 2 + 2 * 2 + 2 * 8)
    assert sum(r["set"] == "test" for r in rows) == 4 * 8
    assert {"controller", "scenario", "gompertz", "success", "control_steps", "cumulative_reward",
            "err_mean_mm", "err_p95_mm", "in_view_fraction", "lost", "start_x_mm"} <= set(rows[0])
    assert "control_disturbance_steps" in rows[-1]
    names = {p.name for p in tmp_path.glob("*.png")}
    assert set(data["plots"]) == names
    for expected in ("fig07_paths_static.png", "fig12_body_static.png", "fig13-14_fins_static.png",
                     "fig15_reward_static.png", "fig09_paths_control_disturbance-gompertz.png",
                     "fig07cd_cost_steps_static.png"):
        assert expected in names
    for p in tmp_path.glob("*.png"):
        check_png(p)
    md = (tmp_path / "summary.md").read_text()
    assert "| static | pid | starts | 1.00 [0.68, 1.00] | 8 of 8 | 25.5 |" in md  # 2 repeats x 4 starts
    assert "| static | pid | test |" in md


def test_env_overrides_nested_and_dotted(tmp_path):
    cfg = EvalRunConfig(env={"task.start.fixed_mm": [[300.0, -200.0]], "task": {"lost_time": 3.0}},
                        max_steps=20, plots=False, episodes=2, test_starts=0)
    res = evaluate(cfg, tmp_path)
    cond = res["conditions"]["static"]
    assert cond["env_overrides"]["task.lost_time"] == 3.0
    assert cond["episodes"] == 2
    assert [r["start_mm"] for r in cond["starts"]["pid"]["per_start"]] == [[300.0, -200.0]]
    assert cond["test"] == {}
    assert not list(tmp_path.glob("*.png"))


def test_all_plot_kinds_for_every_scenario(tmp_path):
    """Every scenario's figures are valid PNGs (short episodes, one repeat)."""
    evaluate(EvalRunConfig(controller="pid", scenarios="all", episodes=1, max_steps=12,
                           test_starts=2), tmp_path)
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 5 * len(SCENARIOS)
    for p in pngs:
        check_png(p)
    for fig in ("fig18_body_line", "fig21_body_random_walk", "fig22_body_push_line",
                "fig23_reward_push", "fig08_paths_state_disturbance", "fig19_fins_line"):
        assert (tmp_path / f"{fig}.png").is_file(), fig


def test_config_errors(tmp_path):
    # each field through buv.validation: the message names the key and what is allowed
    with pytest.raises(ConfigError, match="controller=checkpoint needs checkpoint"):
        EvalRunConfig(controller="checkpoint").validate()
    with pytest.raises(ConfigError, match="controller='x' is not allowed: controller must be one of"):
        EvalRunConfig(controller="x").validate()
    with pytest.raises(EvalError, match="gompertz"):
        EvalRunConfig(gompertz="sometimes").validate()
    with pytest.raises(ConfigError, match="test_starts=-1 is not allowed: test_starts must be an integer >= 0"):
        EvalRunConfig(test_starts=-1).validate()
    with pytest.raises(ConfigError, match=r"hold_min=2 is not allowed: hold_min must be a finite number in \[0, 1\]"):
        EvalRunConfig(hold_min=2).validate()
    with pytest.raises(ConfigError, match="max_steps=0 is not allowed"):
        EvalRunConfig(max_steps=0).validate()
    with pytest.raises(ConfigError, match="pid.p_r=-1"):
        EvalRunConfig(pid=PIDConfig(p_r=-1)).validate()
    with pytest.raises(EvalError):
        load_eval_config({"no_such_key": 1})
    with pytest.raises(ScenarioError, match="known scenarios: static, line"):
        evaluate(EvalRunConfig(scenarios=["statik"]), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(CheckpointLoadError, match="no such run dir or checkpoint file"):
        evaluate(EvalRunConfig(checkpoint=str(tmp_path / "nope")), tmp_path / "out")
    empty = tmp_path / "empty_run"
    empty.mkdir()
    with pytest.raises(CheckpointLoadError, match="no checkpoint found"):
        load_checkpoint_controller(empty)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointLoadError, match="corrupt or unreadable"):
        load_checkpoint_controller(bad)


# --- the CLI ---------------------------------------------------------------------------------------
def test_cli_default_run_and_error(tmp_path):
    out = tmp_path / "run"
    proc = run_m("buv.eval", f"hydra.run.dir={out}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads((out / "metrics.json").read_text())
    assert list(data["conditions"]) == ["static"]
    static = data["conditions"]["static"]
    assert static["starts"]["pid"]["success_rate"] == 1.0 and static["starts"]["pid"]["episodes"] == 4
    assert static["test"]["pid"]["episodes"] == 64  # the default held-out test set
    assert data["wall_time_s"] < 60
    for p in out.glob("*.png"):
        check_png(p)
    proc = run_m("buv.eval", f"hydra.run.dir={tmp_path / 'bad'}", "scenarios=[static,nope]")
    assert proc.returncode != 0
    assert "unknown scenario 'nope'" in proc.stderr and "random_walk" in proc.stderr
    proc = run_m("buv.eval", f"hydra.run.dir={tmp_path / 'bad2'}", "pid.p_r=-1")
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert "eval error: pid.p_r=-1.0 is not allowed: pid.p_r must be" in proc.stderr


# --- checkpoints from the real train command --------------------------------------------------------
def test_checkpoint_eval_on_a_real_sweep(tiny_sweep, tmp_path):
    run0 = tiny_sweep / "0"
    ctl = load_checkpoint_controller(run0)
    assert ctl.kind == "checkpoint" and ctl.label == "ddpg-pid-s0"
    assert ctl.info["checkpoint"].endswith("best.pt")
    # the validation set reproduces the evaluation stored with best.pt by the training loop
    stored = ctl.info["train_eval"]
    val = evaluation.random_starts(ctl.base_env)
    ep = run_controller(ctl, val, 16, seed=RunSeeds(0).seed("validation"))
    m = episode_metrics(ep)
    assert m["cumulative_reward"].mean().item() == pytest.approx(
        stored["eval/cumulative_reward"], abs=1e-3)
    assert m["reached"].float().mean().item() == pytest.approx(stored["eval/reach_rate"])
    assert stored["eval/episodes"] == 16
    # a .pt file and last.pt work too
    last = load_checkpoint_controller(run0 / "checkpoints" / "last.pt")
    assert last.info["checkpoint"].endswith("last.pt") and last.label == "ddpg-pid-s0-last"
    assert load_checkpoint_controller(run0, "last").info["checkpoint"].endswith("last.pt")

    # the whole sweep dir side by side with the PID, through evaluate()
    cfg = EvalRunConfig(checkpoint=str(tiny_sweep), scenarios=["static"], max_steps=40,
                        test_starts=4)
    res = evaluate(cfg, tmp_path)
    labels = list(res["conditions"]["static"]["starts"])
    assert labels == ["ddpg-pid-s0", "ddpg-nosup-s0", "ddpg-pid-s1", "ddpg-nosup-s1", "pid"]
    assert list(res["conditions"]["static"]["test"]) == labels
    for p in tmp_path.glob("*.png"):
        check_png(p)
    for label in labels:
        r = res["conditions"]["static"]["starts"][label]
        assert r["episodes"] == 4 and (r["cumulative_reward"] is None or math.isfinite(
            r["cumulative_reward"]))


def test_a_residual_run_evaluates_beside_the_pid_alone_and_exports_with_its_pid(trained_run, tmp_path):
    """A run trained with ``env.residual.enabled=true`` is evaluated in its own env (the PID plus
    its correction), while the PID baseline beside it runs without the residual PID under it:
    its row is the PID-alone evaluation's to the digit (and the training loop's validation of the
    PID is a plain run's). Its network alone is no controller, so ``buv-export`` puts the run's
    PID in the graph, its state in the memory: the exported policy commands the fins the env
    executed, step by step over an episode."""
    from conftest import metrics_rows, tiny_run_overrides

    from buv import load_policy, make_env
    from buv.export import export_policy

    run = trained_run(*tiny_run_overrides("ddpg", "none"), "env.residual.enabled=true")
    plain = trained_run(*tiny_run_overrides("ddpg", "none"))  # test_video's run, shared
    pid_cols = [{k: v for k, v in r.items() if k.startswith("pid/") and v} for r in
                (metrics_rows(d)[0] for d in (run, plain))]
    assert pid_cols[0] and pid_cols[0] == pid_cols[1]  # the training's PID baseline, too
    kw = {"scenarios": ["static"], "episodes": 1, "max_steps": 40, "test_starts": 4,
          "plots": False}
    both = evaluate(EvalRunConfig(controller="both", checkpoint=str(run), **kw), tmp_path / "b")
    alone = evaluate(EvalRunConfig(controller="pid", **kw), tmp_path / "p")
    cond, ref = both["conditions"]["static"], alone["conditions"]["static"]
    labels = set(cond["test"])
    assert len(labels) == 2 and "pid" in labels
    for set_name in ("starts", "test"):
        assert cond[set_name]["pid"] == ref[set_name]["pid"]
    meta = export_policy(run, "torchscript", out=tmp_path / "policy.pt")
    assert meta["memory"]["layout"] == {"observation": 6, "fins": 2, "pid_state": 5}
    assert meta["in_graph"]["residual"]["scale"] == 1.0  # the run's env.residual
    policy = load_policy(run)
    env = make_env(1, cfg=policy.config.env, seed=3)
    with torch.no_grad():
        td = env.rollout(40, policy, break_when_any_done=True)
    tb, vel = td["target_body"][0], td["vehicle_velocity"][0]
    sensor = torch.cat((tb[:, :2], vel[:, 0:1], vel[:, 2:3]), -1)
    graph = torch.jit.load(str(tmp_path / "policy.pt"))
    memory, got = torch.zeros(1, meta["memory"]["inputs"]["memory"][1]), []
    for t, s in enumerate(sensor):
        fins, memory = graph(s[None], memory, torch.tensor([[float(t == 0)]]))
        got.append(fins[0])
    want = td["next", "fin_command"][0]
    torch.testing.assert_close(torch.stack(got), want, rtol=0, atol=1e-5)
    assert not torch.allclose(want, td["action"][0])  # the executed command is not the network's
    assert len(sensor) > 20
