"""What users actually do, through each public entry point: the training command (concurrent
sweeps, resume paths however spelled, damaged run dirs, signals and failed writes at each phase,
impossible tasks, machines without what the config asks), ``buv.load_policy``, the gymnasium env,
``make_env``, ``buv-export``, ``examples/deploy.py`` and ``buv.report``, fed wrong types, shapes,
dtypes, ranges, NaN/inf and missing or damaged files. Each gets a clear error naming the value
and what is allowed, or works; nothing a refused command does touches another run's files."""

from __future__ import annotations

import math
import os
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from conftest import ROOT, TINY, logged_frames, ok, run_train, start_train, wait_for
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from buv.training.checkpoint import BEST, LAST, load_checkpoint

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


# --- finding 1: a refused concurrent sweep ---------------------------------------------------
def test_a_refused_concurrent_sweep_touches_nothing_of_the_running_one(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=basic", *LONG, "seed=0,1", f"hydra.sweep.dir={sweep}"]
    first = start_train(*args)
    try:
        wait_for(lambda: logged_frames(sweep / "0") > 0, first, timeout=300)
        before = snapshot(sweep)
        second = run_train(*args, "algo=td3", timeout=300)
        refused(second, f"sweep dir {sweep} is in use by another sweep")
        assert first.poll() is None
        after = snapshot(sweep)
        assert {p: after[p] for p in before if p.suffix == ".yaml"} == {
            p: b for p, b in before.items() if p.suffix == ".yaml"}
        assert "name: ddpg" in (sweep / "0" / ".hydra" / "config.yaml").read_text()
    finally:
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=300)
    assert first.returncode == 130 and "Traceback" not in err
    assert load_checkpoint(sweep / "0")["algo"] == "ddpg"
    # the stopped sweep's dir is not reused by a new sweep either: its runs are resumable
    multirun = (sweep / "multirun.yaml").read_bytes()
    third = run_train(*args, timeout=300)
    refused(third, "it holds an earlier sweep's runs (0)", f"resume={sweep / '0'}")
    assert (sweep / "multirun.yaml").read_bytes() == multirun


# --- finding 2: resume, however the path is spelled; damaged run dirs --------------------------
def test_resume_spellings_all_continue_in_the_run_dir_with_its_overrides(trained, tmp_path):
    from buv.train import _resume_argv

    run_dir = copy_run(trained, tmp_path / "p7 dir" / "run 1")
    saved = yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text())
    want = f"hydra.run.dir='{run_dir}'"
    for spelling in (f"resume='{run_dir}'", f'resume="{run_dir}/"', f"resume='{run_dir}/checkpoints'",
                     f"resume='{run_dir}/checkpoints/{LAST}'", f"resume='{run_dir}/checkpoints/{BEST}'"):
        argv = _resume_argv([spelling, "total_frames=224"])
        assert argv == [*saved, spelling, "total_frames=224", want], spelling
    # through the command a user types: the run goes on in its own dir, with its own logger
    proc = ok(run_train(f"resume='{run_dir}/'", "total_frames=224"))
    assert load_checkpoint(run_dir)["counters"]["frames"] == 224
    assert logged_frames(run_dir) == 224 and "resumed from" in proc.stderr + proc.stdout
    assert not (run_dir / "wandb").exists()  # logger=csv re-applied, not the default wandb


@settings(max_examples=200, deadline=None)
@given(path=st.text(st.characters(codec="utf-8", exclude_characters="\\$\x00",
                                  exclude_categories=("Cc", "Cs")), min_size=1, max_size=40)
       .filter(lambda p: not ("'" in p and '"' in p)))
def test_a_quoted_path_reaches_the_config_as_it_was(path):
    """Whatever a run dir is called (bar both quotes, a backslash, a $), resume=<quote_path(dir)>
    (what the messages print and _resume_argv passes back as hydra.run.dir) is read by Hydra as
    that very path."""
    from buv.train import _override_value
    from buv.training.rundir import quote_path

    assert _override_value(f"resume={quote_path(path)}") == path
    assert _override_value(f"hydra.run.dir={quote_path('/' + path)}") == "/" + path


def test_resume_of_a_damaged_run_dir_is_refused_before_hydra_starts(trained, tmp_path):
    from buv.train import ConfigError, _resume_argv

    no_hydra = copy_run(trained, tmp_path / "no_hydra")
    shutil.rmtree(no_hydra / ".hydra")
    with pytest.raises(ConfigError, match=r"overrides.yaml is missing, so the run's overrides"):
        _resume_argv([f"resume={no_hydra}"])
    with pytest.raises(ConfigError, match="no such run dir or checkpoint file"):
        _resume_argv([f"resume={tmp_path / 'nope'}"])
    with pytest.raises(ConfigError, match="is not allowed with -m"):
        _resume_argv(["-m", f"resume={trained}"])
    with pytest.raises(ConfigError, match="a resumed run continues in its own dir"):
        _resume_argv([f"resume={trained}", f"hydra.run.dir={tmp_path / 'elsewhere'}"])
    no_ckpt = copy_run(trained, tmp_path / "no_ckpt")
    shutil.rmtree(no_ckpt / "checkpoints")
    with pytest.raises(ConfigError, match="holds no checkpoint") as err:
        _resume_argv([f"resume={no_ckpt}"])
    assert "Start it over in the same dir with: python -m buv.train num_envs=4" in str(err.value)
    assert str(err.value).endswith(f"hydra.run.dir={no_ckpt}")
    files = snapshot(no_hydra)
    proc = run_train(f"resume={no_hydra}", timeout=120)
    refused(proc, "overrides.yaml is missing")
    assert snapshot(no_hydra) == files


def test_resume_without_metrics_csv_is_refused_and_without_best_pt_writes_a_new_one(trained,
                                                                                    tmp_path):
    run_dir = copy_run(trained, tmp_path / "run")
    (run_dir / "metrics.csv").unlink()
    (run_dir / "checkpoints" / BEST).unlink()
    files = snapshot(run_dir)
    refused(run_train(f"resume={run_dir}", "total_frames=288", timeout=120),
            "metrics.csv is missing, so the rows the run logged up to 192 frames are gone")
    assert snapshot(run_dir) == files
    (run_dir / "metrics.csv").touch()  # what the message says to do to continue without them
    proc = ok(run_train(f"resume={run_dir}", "total_frames=288"))
    assert "best.pt is missing" in proc.stderr + proc.stdout
    assert load_checkpoint(run_dir / "checkpoints" / BEST)["counters"]["frames"] == 288


# --- finding 3: every way a run ends leaves it resumable or reusable, and says how ---------------
def test_a_kill_before_the_first_checkpoint_leaves_a_dir_the_printed_command_reuses(trained,
                                                                                   tmp_path):
    run_dir = tmp_path / "run"
    proc = start_train(*LONG, "checkpoint.interval_frames=100000", "eval.interval_frames=100000",
                       f"hydra.run.dir={run_dir}")
    wait_for(lambda: logged_frames(run_dir) > 0, proc, timeout=300)
    proc.kill()
    proc.communicate()
    assert not (run_dir / "checkpoints" / LAST).exists()
    err = refused(run_train(f"resume={run_dir}", timeout=120), "holds no checkpoint")
    again = shlex.split(err.split("Start it over in the same dir with: ")[1].strip())
    assert again[:3] == ["python", "-m", "buv.train"]
    proc = ok(run_train(*again[3:], "total_frames=192", "checkpoint.interval_frames=96",
                        "eval.interval_frames=96"))
    assert "starting over (its metrics.csv replaced)" in proc.stderr + proc.stdout
    assert load_checkpoint(run_dir)["counters"]["frames"] == 192
    assert len(_frames_column(run_dir)) == len(_frames_column(trained))  # the killed run's rows gone


def _frames_column(run_dir: Path) -> list[str]:
    import csv

    with (run_dir / "metrics.csv").open(newline="") as f:
        return [r["frames"] for r in csv.DictReader(f)]


def test_ctrl_c_twice_and_ctrl_c_during_start_up_say_which_command_carries_on(tmp_path):
    from buv.training.rundir import check_fresh_run_dir

    run_dir = tmp_path / "twice"
    proc = start_train(*LONG, f"hydra.run.dir={run_dir}")
    wait_for(lambda: logged_frames(run_dir) > 0, proc, timeout=300)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)  # within a second: the second aborts the save
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    if (run_dir / "checkpoints" / LAST).is_file():
        assert f"resume={run_dir}" in err
        load_checkpoint(run_dir)
    else:
        assert "start it over with: python -m buv.train" in err
        assert check_fresh_run_dir(run_dir)  # reusable
    start_dir = tmp_path / "start"
    proc = start_train(*LONG, "eval.validation_starts=512", "eval.pid_baseline=true",
                       f"hydra.run.dir={start_dir}")
    wait_for(lambda: (start_dir / "train.log").exists(), proc, timeout=300)
    proc.send_signal(signal.SIGINT)  # while it builds the envs and evaluates the PID baseline
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    assert ("interrupted" in err and "python -m buv.train" in err) or \
        "interrupted before the run started" in err
    check_fresh_run_dir(start_dir)  # not refused: a new run may use the dir


@pytest.mark.parametrize("raised", [SystemExit(130), SystemExit(143), KeyboardInterrupt()])
def test_an_interrupted_run_ignores_a_further_ctrl_c_while_it_exits(monkeypatch, raised):
    """After an interrupted run's message (exit 130 / 143, or a Ctrl-C outside the job) the
    process ignores SIGINT: a late second Ctrl-C would only break the interpreter's exit with an
    atexit traceback after the resume line (seen once in the Ctrl-C-twice test above). Another
    exit leaves Ctrl-C alone."""
    import buv.train as train

    def hydra_main_raising(exc):
        def main():
            raise exc
        return lambda: main

    monkeypatch.setattr(sys, "argv", ["buv.train"])
    old = signal.getsignal(signal.SIGINT)
    try:
        for exc, ignored in ((raised, True), (SystemExit(2), False)):
            signal.signal(signal.SIGINT, signal.default_int_handler)
            monkeypatch.setattr(train, "_hydra_main", hydra_main_raising(exc))
            with pytest.raises(SystemExit) as info:
                train.cli()
            assert info.value.code == (130 if isinstance(exc, KeyboardInterrupt) else exc.code)
            assert (signal.getsignal(signal.SIGINT) is signal.SIG_IGN) == ignored
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_failed_checkpoint_write_says_what_is_intact_and_how_to_go_on(tmp_path):
    run_dir = tmp_path / "run"
    limit = 200_000  # [bytes] metrics.csv and .hydra fit; a checkpoint (~1.6 MB) does not

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = {**os.environ, "WANDB_MODE": "offline", "HYDRA_FULL_ERROR": "0", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-m", "buv.train", *QUIET, f"hydra.run.dir={run_dir}"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
                          preexec_fn=small_files)
    err = refused(proc, "error: writing the run failed: could not write checkpoint", code=1)
    assert "a file-size limit (ulimit -f) of 195 KiB" in err
    assert "Once that is fixed: no checkpoint was written yet, nothing to resume; start it over " \
           "with: python -m buv.train num_envs=4" in err
    assert not list((run_dir / "checkpoints").glob("*.tmp"))


# --- findings 4 and 6: refused through the command, before anything is written -------------------
CLI_REFUSALS = [
    (["env.task.start.mode=fixed", "env.task.start.fixed_mm=[[-500.0,0.0]]"],
     "env.task.start.fixed_mm=[[-500.0, 0.0]] is not allowed: every fixed start must see the "
     "target"),
    (["num_threads=0"], "num_threads=0 is not allowed: num_threads must be an integer >= 1"),
    (["replay.size=1000000000000"], "replay.size=1000000000000 is not allowed here"),
    pytest.param(["device=cuda"], "device='cuda' is not allowed here: torch sees no CUDA GPU",
                 marks=pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU is visible")),
]


@pytest.mark.parametrize(("overrides", "message"), CLI_REFUSALS)
def test_impossible_configs_are_refused_before_anything_is_written(tmp_path, overrides, message):
    run_dir = tmp_path / "run"
    refused(run_train(*QUIET, *overrides, f"hydra.run.dir={run_dir}", timeout=120), message)
    assert not (run_dir / ".hydra").exists() and not (run_dir / "metrics.csv").exists()


def test_a_run_dir_that_cannot_be_written_is_refused_by_name(tmp_path):
    (tmp_path / "file").write_text("")
    bad = tmp_path / "file" / "run"  # as root a chmod'ed dir stays writable; a file never is
    refused(run_train(*QUIET, f"hydra.run.dir={bad}", timeout=120),
            f"hydra.run.dir='{bad}' is not allowed: hydra.run.dir must be a dir this user can "
            "create and write")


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


def test_machine_checks_name_the_value_and_the_limit():
    from buv.config import load_config
    from buv.training.machine import ConfigError, check_machine

    check_machine(load_config({}))
    with pytest.raises(ConfigError, match=r"replay.size=10000000000 is not allowed here: .* GiB"):
        check_machine(load_config({"replay": {"size": 10**10}}))
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="device='cuda:1' is not allowed here"):
            check_machine(load_config({"device": "cuda:1"}))


def test_prioritized_replay_without_torchrls_extension_is_refused_naming_the_way_out(monkeypatch):
    """On a torch that TorchRL's extension was not built for, its prioritized sampler cannot be
    built: said before anything is, with the uniform replay and the pinned torch as the ways on."""
    import buv.training.machine as machine
    from buv.config import load_config

    assert machine.prioritized_replay_loads()  # this stack: constraints.txt's pair
    monkeypatch.setattr(machine, "prioritized_replay_loads", lambda: False)
    with pytest.raises(machine.ConfigError, match=r"replay=prioritized is not allowed here: "
                       r"TorchRL's C\+\+ extension .* use replay=uniform"):
        machine.check_machine(load_config({}))
    machine.check_machine(load_config({"replay": {"kind": "uniform"}}))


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


# --- load_policy, export, deploy: shapes, dtypes, NaN/inf, damaged files -----------------------
@pytest.fixture(scope="module")
def policy(trained):
    import buv

    return buv.load_policy(trained)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(batch=st.lists(st.integers(1, 3), max_size=2),
       dtype=st.sampled_from([torch.float32, torch.float64, torch.float16, torch.int64]),
       last=st.integers(1, 8))
def test_load_policy_acts_on_any_batch_and_real_dtype_and_refuses_other_shapes(policy, batch, dtype,
                                                                               last):
    obs = torch.zeros(*batch, last, dtype=dtype)
    if last != 6:
        with pytest.raises(ValueError, match=rf"observation of shape \[.*{last}\] is not allowed: "
                                             "its last dimension must be 6"):
            policy(obs)
        return
    action = policy(obs)
    assert action.shape == (*batch, 2) and torch.isfinite(action).all()
    assert action.dtype == (dtype if dtype.is_floating_point else torch.float32)
    np_action = policy(obs.numpy())
    assert isinstance(np_action, np.ndarray) and np_action.shape == (*batch, 2)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(batch=st.integers(1, 4), row=st.integers(0, 3), col=st.integers(0, 5),
       bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_load_policy_refuses_nan_and_inf_observations(policy, batch, row, col, bad):
    from tensordict import TensorDict

    obs = torch.zeros(batch, 6)
    obs[row % batch, col] = bad
    with pytest.raises(ValueError, match=rf"observation holds NaN or inf \(rows \[{row % batch}\]"):
        policy(obs)
    with pytest.raises(ValueError, match="observation holds NaN or inf"):
        policy(TensorDict({"observation": obs}, batch_size=[batch]))


def test_load_policy_refuses_non_numbers_and_damaged_checkpoints(policy, trained, tmp_path):
    import buv
    from buv.load import PolicyLoadError

    for bad in ("abc", torch.zeros(6, dtype=torch.bool), torch.tensor(1.0)):
        with pytest.raises(ValueError, match="is not allowed"):
            policy(bad)
    assert policy(torch.zeros(6)).shape == (2,)
    (tmp_path / "cut.pt").write_bytes((trained / "checkpoints" / BEST).read_bytes()[:999])
    (tmp_path / "garbage.pt").write_bytes(b"not a checkpoint")
    for path, message in ((tmp_path / "nope", "no such run dir"),
                          (tmp_path / "cut.pt", "is corrupt or unreadable"),
                          (tmp_path / "garbage.pt", "is corrupt or unreadable")):
        with pytest.raises(PolicyLoadError, match=message):
            buv.load_policy(path)


def test_export_and_deploy_refuse_missing_garbage_and_non_finite_input(trained, tmp_path, capsys):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import deploy
    finally:
        sys.path.pop(0)
    from buv.export import main as export_main

    assert export_main([str(tmp_path / "nope")]) == 2
    (tmp_path / "garbage.pt").write_bytes(b"junk")
    assert export_main([str(tmp_path / "garbage.pt")]) == 2
    assert export_main([str(trained), "format=tflite"]) == 2
    err = capsys.readouterr().err
    assert err.count("export error:") == 3 and "format='tflite' is not allowed" in err
    out = tmp_path / "export" / "policy.onnx"
    assert export_main([str(trained), f"out={out}"]) == 0
    meta = yaml.safe_load(out.with_suffix(".json").read_text())
    assert "NaN" in meta["input"]["finite"]
    policy = deploy.Policy(out)
    assert np.isfinite(policy([0.8, 0.2, 0.0, 0.0])).all()
    for reading in ([0.8, math.nan, 0.0, 0.0], [math.inf, 0.2, 0.0, 0.0]):
        with pytest.raises(ValueError, match="must be finite"):
            policy(reading)
    with pytest.raises(ValueError, match=r"sensor reading of shape \(3,\) is not allowed"):
        policy([0.8, 0.2, 0.0])
    # the graph's defined behaviour on a non-finite reading (documented in buv.export): NaN fins
    raw = policy.session.run(None, {"sensor": np.array([[math.nan, 0.2, 0.0, 0.0]], np.float32)})[0]
    assert np.isnan(raw).all()
    (tmp_path / "garbage.onnx").write_bytes(b"junk")
    shutil.copy(out.with_suffix(".json"), tmp_path / "garbage.json")
    (tmp_path / "lonely.onnx").write_bytes(out.read_bytes())
    capsys.readouterr()
    for path, message in ((tmp_path / "missing.onnx", "missing.onnx: no such file"),
                          (tmp_path / "garbage.onnx", "garbage.onnx is not a readable ONNX model"),
                          (tmp_path / "lonely.onnx", "lonely.json is missing")):
        assert deploy.main([str(path), "--demo", "1", "--no-realtime"]) == 2
        assert message in capsys.readouterr().err
    assert deploy.main([str(out), "--demo", "1", "--no-realtime"]) == 0


# --- finding 5: buv.report ----------------------------------------------------------------------
def test_report_marks_unfinished_runs_and_keeps_tasks_apart(tmp_path):
    from conftest import write_run

    from buv.report import ReportConfig, build_report

    def set_config(run: Path, kind: str, total: int = 10000) -> None:
        cfg = yaml.safe_load((run / ".hydra" / "config.yaml").read_text())
        cfg["env"]["task"]["target"], cfg["total_frames"] = {"kind": kind}, total
        (run / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))

    sweep = tmp_path / "sweep"
    for job, (seed, sup) in enumerate([(0, True), (1, True), (0, False), (1, False)]):
        write_run(sweep / str(job), seed, sup, 3000, 1.0, 10.0, 30.0)
        set_config(sweep / str(job), "static")
    line = sweep / "4"
    write_run(line, 0, True, 3000, 1.0, 10.0, 30.0)
    set_config(line, "line", 20000)  # stopped at 10,000 of 20,000 frames
    (line / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(
        ["seed=0", "supervision=pid", "total_frames=20000", "task=line"]))
    res = build_report(sweep, ReportConfig(n_resamples=10))
    md = (sweep / "report.md").read_text()
    assert "| supervision=pid total_frames=20000 task=line | 1 (1 unfinished) |" in md
    assert "| `4` | supervision=pid total_frames=20000 task=line | 0 | 10000 | unfinished " \
           "(10000 of 20000 frames) |" in md
    assert "| `0` | supervision=pid total_frames=10000 | 0 | 10000 | finished |" in md
    # frames to threshold and the PID baseline: one row / column per task, never pooled
    assert set(res["threshold"]) == {"task.target.kind=static: ddpg/pid", "task.target.kind=static: ddpg/none",
                                     "task.target.kind=line: ddpg/pid"}
    assert "| task.target.kind=line | ddpg | yes | 1/1 (1 unfinished) |" in md
    assert "task.target.kind=line: mean over 1 runs (1 unfinished)" in md
    assert "task.target.kind=static: mean over 4 runs |" in md
    # one configuration is labelled by what it is, not "all runs"
    one = tmp_path / "one"
    write_run(one / "0", 0, True, 3000, 1.0, 10.0, 30.0)
    build_report(one, ReportConfig(n_resamples=10))
    text = (one / "report.md").read_text()
    assert "all runs" not in text and "| supervision=pid total_frames=10000 | 1 |" in text
