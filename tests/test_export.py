"""``buv-export``: the exported ONNX and TorchScript policies (sensor reading in, fin frequencies
out, eq. 5 and optionally eq. 21 inside) match the eager policy on 10,000 random readings, their
JSON says the layout, units, period and config, the ONNX policy flies ``buv/Tracking-v0`` in closed
loop as the eager one does, and ``examples/deploy.py`` runs it without torch."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import ROOT, copy_run, tiny_run_overrides
from tensordict import TensorDict

import buv
from buv.control.pid import make_pid
from buv.envs.factory import mdp_transforms
from buv.export import main as export_main
from buv.load import load_policy
from buv.transforms import GompertzShaping, TrackingState

needs_onnx = pytest.mark.skipif(importlib.util.find_spec("onnxruntime") is None,
                                reason="the [export] extra (onnx, onnxruntime) is not installed")


def clone_pid_into(run_dir: Path) -> None:
    """A few hundred frames teach an actor nothing, and the closed-loop test needs one that flies:
    fit the run's actor to the PID's actions on the states the PID visits, and write it back into
    best.pt (the rest of the checkpoint as the train command wrote it)."""
    torch.manual_seed(0)
    policy = load_policy(run_dir)
    cfg = policy.config
    pid = make_pid(cfg.pid, cfg.env.sim, cfg.env.task, out_key="action")
    env = buv.make_env(64, cfg=cfg.env, transforms=[pid.make_primer()], seed=0)
    with torch.no_grad():
        td = env.rollout(60, pid, break_when_any_done=False)
    obs, act = td["observation"].reshape(-1, 6), td["action"].reshape(-1, 2)
    net = policy.actor.module
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    for _ in range(1000):
        idx = torch.randint(len(obs), (256,))
        loss = (net(obs[idx]) - act[idx]).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    file = run_dir / "checkpoints" / "best.pt"
    state = torch.load(file, weights_only=True)
    state["actor"] = policy.actor.state_dict()
    torch.save(state, file)


@pytest.fixture(scope="module")
def ddpg_run(trained_run, tmp_path_factory) -> Path:
    """The end-to-end tests' tiny DDPG + PID run, copied (its best.pt is rewritten) and taught
    the PID."""
    shared = trained_run(*tiny_run_overrides("ddpg", "pid", "logger=wandb"))
    run = copy_run(shared, tmp_path_factory.mktemp("ddpg") / "run")
    clone_pid_into(run)
    return run


@pytest.fixture(scope="module")
def onnx_file(ddpg_run) -> Path:
    pytest.importorskip("onnxruntime")
    assert export_main([str(ddpg_run), "format=onnx"]) == 0
    return ddpg_run / "export" / "policy.onnx"


def random_readings(n: int = 10_000) -> torch.Tensor:
    """Targets all around the camera's range, some inside the tolerance circle (D = 1)."""
    g = torch.Generator().manual_seed(0)
    u = torch.rand(n, 4, generator=g)
    x = torch.stack((u[:, 0] * 2.0 - 0.3, u[:, 1] * 3.0 - 1.5, u[:, 2] * 0.6 - 0.3,
                     u[:, 3] * 2.0 - 1.0), -1)
    near = torch.rand(n // 10, 2, generator=g) * 0.02 - 0.01  # within 1.4 cm of P_c
    x[: n // 10, 0], x[: n // 10, 1] = 0.4 + near[:, 0], near[:, 1]
    return x


def eager(policy, sensor: torch.Tensor, shaped: bool) -> torch.Tensor:
    """The env's own path: TrackingState on the raw keys, the policy, the env's clip, GompertzShaping."""
    (state,) = [t for t in mdp_transforms(policy.config.env) if isinstance(t, TrackingState)]
    tb = torch.cat((sensor[:, :2], torch.atan2(sensor[:, 1:2], sensor[:, 0:1])), -1)
    vel = torch.stack((sensor[:, 2], torch.zeros(len(sensor)), sensor[:, 3]), -1)
    td = state._call(TensorDict(target_body=tb, vehicle_velocity=vel, batch_size=[len(sensor)]))
    with torch.no_grad():
        a = policy(td["observation"]).clamp(-1, 1)
    return GompertzShaping(policy.config.env.shaping)._inv_apply_transform(a) if shaped else a


@needs_onnx
def test_onnx_policy_matches_the_eager_one_on_10000_readings(ddpg_run, onnx_file):
    import onnxruntime as ort

    sensor = random_readings()
    session = ort.InferenceSession(str(onnx_file))
    out = session.run(None, {"sensor": sensor.numpy()})[0]
    ref = eager(load_policy(ddpg_run), sensor, shaped=False).numpy()
    assert out.shape == (10_000, 2)
    np.testing.assert_allclose(out, ref, atol=1e-5, rtol=0)
    assert np.abs(ref).max() <= 1.0 and ref.std() > 0.05  # a policy that does something


@pytest.mark.filterwarnings("ignore:.*torch.jit.*deprecated.*:FutureWarning")
@pytest.mark.parametrize("run,shaped", [("ddpg_run", True), ("sac_run", False)])
def test_torchscript_policy_matches_the_eager_one_on_10000_readings(request, tmp_path, run, shaped):
    run_dir = request.getfixturevalue(run)
    out_file = tmp_path / "policy.pt"
    assert export_main([str(run_dir), "format=torchscript", f"gompertz={str(shaped).lower()}",
                        f"out={out_file}"]) == 0
    module = torch.jit.load(str(out_file))
    sensor = random_readings()
    with torch.no_grad():
        out = module(sensor)
    ref = eager(load_policy(run_dir), sensor, shaped)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=0)
    if shaped:  # eq. 21's output is quantised to the fins' 0.1 steps, at most 0.6
        assert torch.allclose(out * 10, (out * 10).round(), atol=1e-4) and out.abs().max() <= 0.6 + 1e-6
    meta = json.loads(out_file.with_suffix(".json").read_text())
    assert (meta["in_graph"]["gompertz"] is not None) == shaped
    assert meta["config"]["algo"]["name"] == run.split("_")[0]


@needs_onnx
def test_json_gives_layout_units_control_period_and_the_run_config(onnx_file):
    meta = json.loads(onnx_file.with_suffix(".json").read_text())
    assert [(c["name"], c["unit"]) for c in meta["input"]["layout"]] == [
        ("x_o", "m"), ("y_o", "m"), ("u", "m/s"), ("r", "rad/s")]
    assert [c["name"] for c in meta["output"]["layout"]] == ["f_1", "f_2"]
    assert meta["control_period_s"] == 0.25
    assert meta["in_graph"]["tolerance_m"] == pytest.approx(0.015)
    assert meta["in_graph"]["gompertz"] is None  # auto: the run trained without the shaping
    assert meta["config"]["num_envs"] == 4 and meta["file"] == "policy.onnx"


def load_deploy():
    spec = importlib.util.spec_from_file_location("deploy", ROOT / "examples" / "deploy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fly(env, act, seed: int) -> tuple[bool, int, list]:
    obs, info = env.reset(seed=seed)
    actions = []
    for _ in range(120):
        a = act(obs, info)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    return bool(info["reached"][0]), int(info["steps_to_reach"][0]), actions


@needs_onnx
def test_exported_onnx_policy_flies_to_the_target_as_the_eager_one_does(ddpg_run, onnx_file):
    policy, deployed = load_policy(ddpg_run), load_deploy().Policy(onnx_file)
    env = gym.make("buv/Tracking-v0", task={"max_steps": 120})

    def eager_act(obs, info):
        with torch.no_grad():
            return policy(torch.as_tensor(obs)).numpy()

    def onnx_act(obs, info):  # what the vehicle measures, not the MDP state
        tb, vel = info["target_body"], info["vehicle_velocity"]
        return deployed([tb[0], tb[1], vel[0], vel[2]])

    for seed in (0, 1, 2):
        reached_e, steps_e, acts_e = fly(env, eager_act, seed)
        reached_o, steps_o, acts_o = fly(env, onnx_act, seed)
        assert reached_e and reached_o and steps_o == steps_e
        np.testing.assert_allclose(np.array(acts_o[:steps_e]), np.array(acts_e[:steps_e]), atol=1e-4)


@needs_onnx
def test_deploy_example_runs_the_control_loop_without_torch(onnx_file):
    code = ("import runpy, sys; sys.modules['torch'] = None; "  # any torch import fails
            f"sys.argv = ['deploy.py', {str(onnx_file)!r}, '--demo', '3', '--no-realtime']; "
            f"runpy.run_path({str(ROOT / 'examples' / 'deploy.py')!r}, run_name='__main__')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("sensor ['x_o [m]', 'y_o [m]', 'u [m/s]', 'r [rad/s]'] every 0.25 s")
    assert len([line for line in lines if line.startswith("fins f_1=")]) == 3


def test_control_loop_keeps_the_period_on_a_deadline_clock(monkeypatch):
    pytest.importorskip("onnxruntime")
    deploy = load_deploy()
    clock = {"t": 0.0}
    sleeps = []
    monkeypatch.setattr(deploy.time, "monotonic", lambda: clock["t"])
    monkeypatch.setattr(deploy.time, "sleep", lambda s: (sleeps.append(s), clock.update(t=clock["t"] + s)))

    class Slow:  # a policy that takes 0.1 s of the 0.25 s period
        period = 0.25

        def __call__(self, x):
            clock["t"] += 0.1
            return np.zeros(2)

    assert deploy.control_loop(Slow(), lambda: np.zeros(4), lambda f: None, steps=3) == 3
    assert sleeps == pytest.approx([0.15, 0.15, 0.15])


@pytest.mark.parametrize("argv,message", [
    (["{run}", "format=tflite"], "format='tflite' is not allowed"),
    (["{run}", "gompertz=maybe"], "gompertz='maybe' is not allowed"),
    (["{run}", "colour=red"], "colour='red': unknown key"),
    ([], None),
    (["format=onnx"], "give one run dir or .pt file"),
    (["/no/such/run"], "no such run dir or checkpoint file"),
])
def test_bad_arguments_fail_before_work_naming_the_key(sac_run, capsys, argv, message):
    code = export_main([a.format(run=sac_run) for a in argv])
    if message is None:  # no arguments: the usage
        assert code == 0 and "buv-export" in capsys.readouterr().out
    else:
        assert code == 2 and message in capsys.readouterr().err
    assert not (sac_run / "export").exists()


def test_a_lone_pt_exports_too(sac_run, tmp_path):
    lone = tmp_path / "policy_in.pt"
    shutil.copy(sac_run / "checkpoints" / "last.pt", lone)
    if not torch.load(lone, weights_only=True).get("config"):
        pytest.skip("checkpoints of this tree carry no config: a lone .pt needs its run dir")
    assert export_main([str(lone), "format=torchscript", f"out={tmp_path / 'p.pt'}"]) == 0
