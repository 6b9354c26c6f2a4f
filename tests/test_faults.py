"""Nothing lost, nothing silently wrong, through ``python -m buv.train`` as a user types it:
Ctrl-C / SIGTERM save and exit 130 / 143, a resume continues exactly (metrics.csv equal to an
uninterrupted run's), kill -9 at random moments loses at most a checkpoint interval, a refused
resume leaves the run's files alone, a second run in a used dir fails at once, bad checkpoints
and impossible configs fail before anything runs, each error printed once."""

from __future__ import annotations

import random
import signal
import subprocess
import time
from pathlib import Path

import pytest
import torch
from conftest import (
    TINY,
    composed,
    logged_frames,
    metrics_rows,
    ok,
    run_train,
    start_train,
    wait_for,
)

from buv.training.checkpoint import BEST, LAST, load_checkpoint

# TINY's sizes, a longer budget, pushes on; checkpoints every 64 frames.
LONG = [*TINY, "total_frames=384", "checkpoint.interval_frames=64", "logger=csv",
        "disturbance=push", "env.disturbance.push.prob=0.3", "eval.pid_baseline=false"]


@pytest.fixture(scope="module")
def reference(trained_run) -> Path:
    """The uninterrupted run every interrupted one must reproduce (shared: read only)."""
    return trained_run(*LONG)


def stop(proc: subprocess.Popen, sig: int, code: int, run_dir: Path) -> None:
    proc.send_signal(sig)  # as Ctrl-C (a Python driver: a background shell job ignores SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err[-3000:]
    lines = [ln for ln in err.strip().splitlines() if "interrupted by" in ln]
    assert len(lines) == 1 and f"resume={run_dir}" in lines[0] and "Traceback" not in err
    assert (run_dir / "train.log").read_text().count("interrupted by") == 1


def test_ctrl_c_saves_and_resume_equals_the_uninterrupted_run(tmp_path, reference):
    run_dir = tmp_path / "run"
    proc = start_train(*LONG, f"hydra.run.dir={run_dir}")
    wait_for(lambda: logged_frames(run_dir) >= 96, proc)
    stop(proc, signal.SIGINT, 130, run_dir)
    state = load_checkpoint(run_dir)
    assert 96 <= state["counters"]["frames"] < 384
    ok(run_train(f"resume={run_dir}"))
    assert metrics_rows(run_dir) == metrics_rows(reference)
    assert load_checkpoint(run_dir)["counters"]["frames"] == 384


def test_kill_9_at_random_moments_then_resume(tmp_path, reference):
    """Fault injection: SIGKILL three times at random moments, resume each time; the run
    finishes, its checkpoints load, no kill loses more than the checkpoint interval, and the
    final metrics.csv equals the uninterrupted run's."""
    rng = random.Random(0)
    run_dir = tmp_path / "run"
    args, finished = [*LONG, f"hydra.run.dir={run_dir}"], False
    for kill in range(3):
        proc = start_train(*args)
        target = logged_frames(run_dir) + 64
        t0 = time.monotonic()  # until a new checkpoint is past the target, or the run has ended
        while proc.poll() is None and not ((run_dir / "checkpoints" / LAST).is_file()
                                           and logged_frames(run_dir) >= target):
            assert time.monotonic() - t0 < 120, "timed out"
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 1.0))
        before = logged_frames(run_dir)
        proc.kill()
        proc.communicate()
        if proc.returncode == 0:
            finished = True  # it ended before the kill landed
            break
        state = load_checkpoint(run_dir)  # the last checkpoint survives a kill mid-write
        assert state["counters"]["frames"] >= before - 64, (kill, before)  # interval_frames=64
        args = [f"resume={run_dir}"]
    if not finished:
        ok(run_train(f"resume={run_dir}"))
    assert load_checkpoint(run_dir)["counters"]["frames"] == 384
    load_checkpoint(run_dir / "checkpoints" / BEST)
    assert not list((run_dir / "checkpoints").glob("*.tmp"))  # orphans removed on the next save
    assert metrics_rows(run_dir) == metrics_rows(reference)


def test_refused_resume_changes_nothing_and_pt_resume_keeps_the_run_dir(tmp_path, reference):
    run_dir = tmp_path / "run"
    ok(run_train(*TINY, "logger=csv", "eval.pid_baseline=false", f"hydra.run.dir={run_dir}"))
    files = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    proc = run_train(f"resume={run_dir}", "algo=sac", "total_frames=320", timeout=120)
    assert proc.returncode == 2
    assert "algo.name='sac' (the run has 'ddpg')" in proc.stderr
    assert proc.stderr.count("algo.name='sac'") == 1  # printed once
    assert {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()} == files
    # resume=<run>/checkpoints/last.pt: same run dir, same overrides
    ok(run_train(f"resume={run_dir / 'checkpoints' / LAST}", "total_frames=256"))
    assert load_checkpoint(run_dir)["counters"]["frames"] == 256
    assert load_checkpoint(run_dir)["algo"] == "ddpg"
    assert "- algo.batch_size=32" in (run_dir / ".hydra" / "overrides.yaml").read_text()


def test_a_run_older_than_an_option_resumes_at_its_default_and_not_off_it():
    """A checkpoint written before an option existed lacks its key (here env.residual.penalty):
    the resume takes the option's schema default for the run (the behaviour it had) and goes
    on; a resume that would set it otherwise is refused, saying so."""
    from buv.config import ConfigError, schema_defaults, to_container
    from buv.training.rundir import check_resume_config

    cfg = composed(*TINY)
    saved = to_container(cfg)
    del saved["env"]["residual"]["penalty"]
    ckpt = {"config": saved, "counters": {"frames": 64}, "path": "old/last.pt"}
    check_resume_config(ckpt, cfg, to_container(cfg), schema_defaults(cfg.algo.name))
    with pytest.raises(ConfigError, match=r"env.residual.penalty=0.0 \(the run has None\)"):
        check_resume_config(ckpt, cfg, to_container(cfg))  # no defaults: the key is unknown
    off = composed(*TINY, "env.residual.penalty=0.5")
    with pytest.raises(ConfigError, match=r"env.residual.penalty=0.5 \(the run has 0.0, the "
                                          r"default of an option added since\)"):
        check_resume_config(ckpt, off, to_container(off), schema_defaults(off.algo.name))


def test_second_run_in_a_busy_run_dir_fails_at_once_and_sigterm_saves(tmp_path):
    run_dir = tmp_path / "run"
    first = start_train(*LONG, "total_frames=100000", f"hydra.run.dir={run_dir}")
    try:
        wait_for(lambda: logged_frames(run_dir) > 0, first)
        second = run_train(*LONG, f"hydra.run.dir={run_dir}", timeout=120)
        assert second.returncode == 2 and "in use by another training process" in second.stderr
        assert first.poll() is None
    finally:
        if first.poll() is None:
            stop(first, signal.SIGTERM, 143, run_dir)  # what Slurm sends before a kill
    assert load_checkpoint(run_dir)["counters"]["frames"] >= 64
    # and a finished run's dir is not reused by a fresh run
    proc = run_train(*LONG, f"hydra.run.dir={run_dir}", timeout=120)
    assert proc.returncode == 2 and f"resume={run_dir}" in proc.stderr


BAD = [  # (override, message): the probes
    ("+total_frame=100", "total_frame: no such key in the training config (did you mean total_frames?)"),
    ("+algo.actor_lrr=5", "algo.actor_lrr: no such key in the training config (did you mean algo.actor_lr?)"),
    ("replay.size=16", "replay.size=16 is not allowed: replay.size must be >= algo.batch_size=32"),
    ("total_frames=64", "total_frames=64 is not allowed: total_frames must be >= 65"),
    ("env.sim.vehicle.fin_lag=0.01", "env.sim.vehicle.fin_lag=0.01 is not allowed"),
    ("env.sim.vehicle.k_a=1000", "env.sim.physics_dt=0.05 is not allowed"),
    ("env.task.target.speed=inf", "env.task.target.speed=inf is not allowed"),
]


@pytest.mark.parametrize(("override", "message"), BAD)
def test_bad_config_is_refused_while_loading(override, message):
    from conftest import composed

    from buv.validation import ConfigError

    with pytest.raises(ConfigError) as err:
        composed(*TINY, override)
    assert message in str(err.value)


@pytest.mark.parametrize(("override", "message"), [BAD[0], BAD[3]])
def test_bad_config_fails_before_anything_runs(tmp_path, override, message):
    run_dir = tmp_path / "run"
    proc = run_train(*TINY, override, f"hydra.run.dir={run_dir}", timeout=120)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr[-2000:]
    assert proc.stderr.count(message) == 1 and "Traceback" not in proc.stderr
    assert not (run_dir / "metrics.csv").exists() and not (run_dir / ".hydra").exists()


def test_empty_last_pt_is_a_clear_error(tmp_path):
    ck = tmp_path / "run" / "checkpoints"
    ck.mkdir(parents=True)
    (ck / LAST).write_bytes(b"")
    proc = run_train(f"resume={tmp_path / 'run'}", *TINY, f"hydra.run.dir={tmp_path / 'run'}",
                     timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("is empty (0 bytes)") == 1


def test_truncated_checkpoint_and_orphaned_temp_files(tmp_path, reference):
    from buv.training.checkpoint import CheckpointError, save_checkpoint

    (tmp_path / "cut.pt").write_bytes((reference / "checkpoints" / LAST).read_bytes()[:999])
    with pytest.raises(CheckpointError, match="is corrupt or unreadable"):
        load_checkpoint(tmp_path / "cut.pt")
    orphan = tmp_path / f"{LAST}.abc123.tmp"  # what a kill mid-write leaves
    orphan.write_bytes(b"partial")
    save_checkpoint(tmp_path / LAST, {"learner": {}, "schedules": {}, "counters": {}, "rng": {}})
    assert not orphan.exists()


def test_non_finite_loss_stops_training_with_a_diagnostic_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    proc = run_train(*TINY, "logger=csv", "eval.pid_baseline=false", "env.reward.r0=1e30",
                     f"hydra.run.dir={run_dir}", timeout=120)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.count("training diverged at") == 1 and "loss_critic" in proc.stderr
    state = load_checkpoint(run_dir / "checkpoints" / "nonfinite.pt")
    assert "sample" in state and state["counters"]["frames"] > 0


def test_resuming_a_finished_run_is_a_no_op_and_a_smaller_budget_is_refused(tmp_path):
    """A kill that lands after the final last.pt (or a Slurm requeue of a finished job) resumes
    to nothing: exit 0, the checkpoint and metrics untouched, also where total_frames is not a
    whole number of batches (180 of 32: the run collects 192); a budget below what is done fails."""
    run_dir = tmp_path / "run"
    ok(run_train(*TINY, "total_frames=180", "logger=csv", "eval.pid_baseline=false",
                 f"hydra.run.dir={run_dir}"))
    before = load_checkpoint(run_dir)["counters"]["frames"]
    assert before == 192
    rows = metrics_rows(run_dir)
    proc = ok(run_train(f"resume={run_dir}"))
    assert "nothing to do" in proc.stderr + proc.stdout
    assert load_checkpoint(run_dir)["counters"]["frames"] == before
    assert metrics_rows(run_dir) == rows
    proc = run_train(f"resume={run_dir}", f"total_frames={before - 64}", timeout=120)
    assert proc.returncode == 2 and f"must be > {before - 32} when resuming" in proc.stderr


def test_a_ctrl_c_while_the_config_is_composed_takes_effect_after_it():
    """OmegaConf would turn a KeyboardInterrupt inside ``OmegaConf.structured`` into an unrelated
    AttributeError: ``buv.train`` holds Ctrl-C over the composition and raises it right after."""
    from buv.train import _signals_held

    # Python's Ctrl-C handler, as from a terminal: a suite started from a background job
    # inherits SIGINT ignored, and raising it would then do nothing
    found = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        steps = []
        with pytest.raises(KeyboardInterrupt):
            with _signals_held():
                signal.raise_signal(signal.SIGINT)
                steps.append("composed")  # not interrupted
        assert steps == ["composed"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored
    finally:
        signal.signal(signal.SIGINT, found)


def test_a_ctrl_c_inside_a_to_module_context_is_still_a_ctrl_c():
    """A second Ctrl-C raises KeyboardInterrupt wherever the update is; inside tensordict's
    ``to_module`` context (TorchRL's target-value pass) it leaves as a RuntimeError about a
    tensordict's truth value, which ``buv.train`` must still report as the interrupt (exit 130,
    no traceback), not as a crash."""
    from tensordict import TensorDict

    from buv.train import _interrupt_behind

    net = torch.nn.Linear(2, 2)
    params = TensorDict.from_module(net).clone()
    with pytest.raises(BaseException) as caught:
        with params.to_module(net, preserve_module_state=False):
            raise KeyboardInterrupt
    assert isinstance(_interrupt_behind(caught.value), KeyboardInterrupt)
    assert _interrupt_behind(RuntimeError("unrelated")) is None


def test_the_second_signal_of_a_stop_is_remembered_whatever_it_turns_into():
    """The second Ctrl-C raises KeyboardInterrupt wherever the run is, and a checkpoint write it
    interrupts reports a RuntimeError ("unexpected pos") instead: ``buv.train`` asks
    ``aborted_by`` so that either way the command ends as interrupted (exit 130)."""
    from buv.training import loop

    found = signal.getsignal(signal.SIGINT)
    stop = loop._StopRequest()
    try:
        stop._handle(signal.SIGINT, None)  # the first: stop after the batch in hand
        assert loop.aborted_by() is None and stop.signum == signal.SIGINT
        with pytest.raises(KeyboardInterrupt):
            stop._handle(signal.SIGINT, None)  # the second: abort
        assert loop.aborted_by() == signal.SIGINT
    finally:
        loop._ABORTS.clear()
        signal.signal(signal.SIGINT, found)


def test_a_checkpoint_holds_the_written_replay_rows_only_and_restores_the_buffer(tmp_path):
    """``replay_state`` keeps the ``len(rb)`` rows written (TorchRL allocates the whole storage at
    the first write; the rest is uninitialised memory, which made two identical runs'
    checkpoints differ); through ``torch.save`` and a ``weights_only`` load into a fresh buffer
    the rows, the priorities and the next sample are the original's."""
    from tensordict import TensorDict

    from buv.replay import make_replay_buffer
    from buv.training.checkpoint import load_replay_state, replay_state

    def buffer(seed):
        return make_replay_buffer(batch_size=16, generator=torch.Generator().manual_seed(seed))

    g = torch.Generator().manual_seed(0)
    rb = buffer(0)
    rb.extend(TensorDict({"observation": torch.randn(300, 6, generator=g),
                          "next": {"reward": torch.randn(300, 1, generator=g)}}, [300]))
    sample = rb.sample()
    sample.set("td_error", torch.rand(16, generator=g))
    rb.update_tensordict_priority(sample)
    state = replay_state(rb)
    rows = state["storage"]["_storage"]
    assert {k: v.shape[0] for k, v in rows.items()} == {k: 300 for k in rows}
    torch.save(state, tmp_path / "replay.pt")
    restored = buffer(1)
    load_replay_state(restored, torch.load(tmp_path / "replay.pt", weights_only=True))
    assert len(restored) == 300 and len(restored.storage) == 300
    assert torch.equal(restored.storage[:300]["observation"], rb.storage[:300]["observation"])
    a, b = rb.sample(), restored.sample()
    assert torch.equal(a["index"], b["index"]) and torch.equal(a["priority_weight"],
                                                                b["priority_weight"])
    assert torch.equal(a["next", "reward"], b["next", "reward"])
