"""``python -m buv.bench env|train|solve`` end to end on tiny budgets (figures are not asserted:
no timed tests), the plain-torch floors, the train rows' clock, and the solve table's censoring."""

import time

import pytest
import torch
from conftest import ok, run_m

from buv.algorithms import ALGORITHMS, get_algorithm
from buv.bench import main


def _table(out: str) -> list[list[str]]:
    lines = [line for line in out.splitlines() if line.startswith("|")]
    return [[c.strip() for c in line.split("|")[1:-1]] for line in lines]


def test_bench_env_prints_the_table_with_ratios():
    out = ok(run_m("buv.bench", "env", "--sizes", "1", "8", "--compile", "--budget", "400")).stdout
    table = _table(out)
    assert table[0][:2] == ["backend", "N"]
    rows = table[2:]
    assert [r[0] for r in rows] == ["gymnasium loop", "torchrl fused eager", "torchrl fused eager",
                                    "torchrl unfused eager", "simulator only, eager"]
    assert [int(r[1]) for r in rows] == [1, 1, 8, 8, 8]
    assert float(rows[0][4]) == 1.0
    assert all(float(r[3].replace(",", "")) > 0 for r in rows)


def test_bench_train_has_one_row_per_registered_algorithm(capsys):
    pytest.importorskip("stable_baselines3")
    from buv.bench.floor import FLOORS
    from buv.bench.sb3 import sb3_class

    assert main(["train", "--seconds", "0.01", "--loop-frames", "256", "--sb3-steps", "5",
                 "--pairs", "1", "--set", "collector.init_frames=256"]) == 0
    table = _table(capsys.readouterr().out)
    assert table[0][:5] == ["algo", "batch", "floor upd/s", "update upd/s", "x floor"]
    rows = table[2:]
    assert [r[0] for r in rows] == list(ALGORITHMS)
    for r in rows:
        cols = dict(zip(table[0], r, strict=True))
        measured = ["update upd/s", "sample+update+prio upd/s", "loop upd/s", "loop frames/s"]
        measured += ["floor upd/s", "x floor"] if r[0] in FLOORS else []
        measured += ["SB3 upd/s", "x SB3"] if sb3_class(r[0]) is not None else []
        assert all(float(cols[c].replace(",", "")) > 0 for c in measured), r
        if "x SB3" in measured:  # one pair: its ratio is the range's both ends
            low, high = (float(x) for x in cols["x SB3 range"].split("-"))
            assert low == float(cols["x SB3"]) == high, r
            measured.append("x SB3 range")
        assert all(cols[c] == "n/a" for c in cols if c not in measured and c not in ("algo", "batch"))


def test_loop_rates_are_the_steady_loops_without_its_set_up_and_warm_up():
    """The loop's rates are of the frames and updates the longer run adds: 2 batches of 256
    frames at 64 updates each, so updates / frames is the update-to-data ratio exactly (the longer
    run's totals, its warm-up frames without updates included, would give 192 / 1024)."""
    from buv.bench.train import LOOP_OVERRIDES, loop_rates

    rates = loop_rates([*LOOP_OVERRIDES, "collector.init_frames=256"], "ddpg", 512)
    assert rates["loop updates/s"] > 0
    assert rates["loop updates/s"] / rates["loop frames/s"] == pytest.approx(0.25, rel=1e-12)


def test_alternated_rates_count_this_threads_cpu_time_not_the_wall_clock():
    """A call that sleeps costs the thread almost no CPU time, so its rate is far above a call
    that spins 1 ms of CPU time, however long either takes on the wall clock or how loaded the
    machine is (a bound on the rate, not a timing of buv)."""
    from buv.bench.train import alternated_rates

    def spin():
        t0 = time.thread_time()
        while time.thread_time() - t0 < 1e-3:
            pass

    rates = alternated_rates({"spin": spin, "sleep": lambda: time.sleep(5e-4)}, seconds=0.02)
    assert rates["spin"] <= 1000
    assert rates["sleep"] > 10 * rates["spin"]


@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_sb3_baseline_gets_buvs_settings_where_the_algorithm_has_them(algo):
    """SB3's model (SB3 or its contrib package) has the config's batch, gamma, rate and Fig. 4
    widths, TD3's delay and smoothing, and its actor steps as often as buv's (CrossQ: every
    update, not SB3's every third); REDQ has no SB3 counterpart."""
    pytest.importorskip("sb3_contrib")
    from buv.bench.sb3 import sb3_class, sb3_model
    from buv.bench.train import LOOP_OVERRIDES, train_config

    cls = sb3_class(algo)
    assert (cls is None) == (algo == "redq")
    if cls is None:
        return
    assert cls.__name__.lower() == algo
    cfg = train_config(algo, LOOP_OVERRIDES)
    model = sb3_model(cfg)
    a = cfg.algo
    assert (model.batch_size, model.gamma, model.learning_rate) == (a.batch_size, a.gamma,
                                                                    a.actor_lr)
    assert model.policy_kwargs["net_arch"]["pi"] == list(cfg.model.actor_hidden)
    if hasattr(model, "policy_delay"):
        assert model.policy_delay == get_algorithm(algo).policy_delay(a)
    if algo == "td3":
        assert (model.target_policy_noise, model.target_noise_clip) == (a.policy_noise,
                                                                        a.noise_clip)
    if algo != "crossq":  # CrossQ has no target networks, so no tau
        assert model.tau == cfg.target_update.tau


def test_bench_solve_runs_and_censors_the_unsolved(capsys):
    assert main(["solve", "--seeds", "0", "--frames", "300", "--eval-every", "256", "--sb3-algos",
                 "--set", "collector.init_frames=256"]) == 0
    rows = _table(capsys.readouterr().out)[2:]
    assert [r[0] for r in rows] == [  # no SB3 rows
        "buv (make train default: DDPG + PID + PER + 3-step returns)"]
    # 300 frames solve nothing: shown censored, never as a number of frames; the seconds it ran
    # are a lower bound, and there is no baseline median to compare with
    assert rows[0][1:3] == ["0/1", ">300 frames"]
    assert rows[0][3].startswith(">") and float(rows[0][3][1:]) > 0
    assert rows[0][4] == "n/a"


@pytest.mark.parametrize("defaults", [True, False])
def test_sb3_solve_run_evaluates_with_buvs_evaluation(defaults, tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    import tempfile

    from buv.bench.solve import sb3_time_to_solve

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3's own logger writes
    outcome = sb3_time_to_solve("td3", 0, 260, defaults, ["eval.interval_frames=130"])
    assert not outcome.solved and outcome.frames == 260 and outcome.seconds > 0
    assert not list(tmp_path.iterdir())  # no SB3-<time> dir left behind


def test_solve_summary_reports_medians_only_when_most_seeds_solved():
    from buv.bench.solve import Outcome, summarize

    def ok(frames, seconds):
        return Outcome(frames, seconds, True)

    def censored(seconds):
        return Outcome(5000.0, seconds, False)

    all_solved = [ok(1000.0, 10.0), ok(3000.0, 30.0), ok(2000.0, 20.0)]
    assert summarize(all_solved, all_solved) == {
        "solved": "3/3", "frames": "2,000 [1,000, 3,000]", "seconds": "20 [10, 30]", "x buv": "1.0"}
    one_censored = summarize([ok(1000.0, 10.0), censored(70.0), ok(2000.0, 20.0)])
    assert one_censored["solved"] == "2/3"
    assert one_censored["frames"] == "2,000 [1,000, >5,000]"
    assert one_censored["seconds"] == "20 [10, >70]"
    assert "x buv" not in one_censored  # no baseline given
    # most seeds censored: no median, only what they ran for; against a baseline a lower bound
    mostly = summarize([ok(1000.0, 10.0), censored(80.0), censored(60.0)], all_solved)
    assert mostly["frames"] == ">5,000 frames" and mostly["seconds"] == ">60"
    assert mostly["x buv"] == ">3.0"  # 60 s at least, against the baseline's median 20 s
    half = summarize([ok(1000.0, 40.0), ok(3000.0, 80.0), censored(90.0)], all_solved)
    assert half["seconds"] == "80 [40, >90]" and half["x buv"] == "4.0"


def test_ddpg_floor_computes_the_learners_td_error():
    """The floor is the same algorithm: with the learner's weights it gives the same |delta|."""
    from tensordict import TensorDict

    from buv.algorithms import Learner, get_algorithm
    from buv.bench.floor import DDPGFloor
    from buv.bench.train import LOOP_OVERRIDES, train_config
    from buv.envs import make_env

    torch.manual_seed(0)
    cfg = train_config("ddpg", LOOP_OVERRIDES)
    algo, target, model = cfg.algo, cfg.target_update, cfg.model
    spec = make_env(1).action_spec
    entry = get_algorithm("ddpg")
    actor, critic = entry.make_actor(model, spec), entry.make_critic(model)
    learner = Learner(algo, target, actor, critic, spec)
    floor = DDPGFloor(algo, target, model)
    floor.actor.load_state_dict(actor.module.state_dict())
    floor.critic.load_state_dict(critic.module.state_dict())
    for src, dst in ((floor.actor, floor.t_actor.targets[0]), (floor.critic, floor.t_critic.targets[0])):
        dst.load_state_dict(src.state_dict())
    g = torch.Generator().manual_seed(1)
    obs, act, rew, nobs = (torch.randn(32, d, generator=g) for d in (6, 2, 1, 6))
    term = torch.rand(32, 1, generator=g) < 0.3
    batch = TensorDict({"observation": obs, "action": act.clamp(-1, 1), "next": {
        "observation": nobs, "reward": rew, "terminated": term, "done": term,
        "truncated": torch.zeros_like(term)}}, [32])
    learner.update(batch)
    td_floor = floor.update(obs, act.clamp(-1, 1), rew, nobs, term, torch.ones(32, 1))
    torch.testing.assert_close(td_floor, batch["td_error"], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_every_floor_update_moves_the_nets_and_returns_priorities(algo):
    from buv.bench.floor import FLOORS, random_batch
    from buv.bench.train import LOOP_OVERRIDES, train_config

    torch.manual_seed(0)
    cfg = train_config(algo, LOOP_OVERRIDES)
    model = cfg.model
    floor = FLOORS[algo](cfg.algo, cfg.target_update, model)
    before = [p.clone() for p in floor.actor.parameters()]
    batch = random_batch(16, model, torch.Generator().manual_seed(0))
    for _ in range(2):  # TD3's actor moves on the second update
        td = floor.update(*batch)
    assert td.shape == (16,) and (td >= 0).all()
    assert any(not torch.equal(a, b) for a, b in zip(before, floor.actor.parameters(), strict=True))


def test_bench_scale_prints_the_env_table_then_one_train_table_per_batch(capsys):
    """The device check's one command, on the CPU at tiny sizes: the env rows at each N, then per
    batch size the update rows of the algorithms asked for, the loop measured at the loop's batch
    alone (``n/a`` elsewhere), no SB3 column measured."""
    assert main(["scale", "--device", "cpu", "--sizes", "4", "8", "--compile", "--budget", "200",
                 "--batches", "16", "32", "--algos", "td3", "--seconds", "0.01",
                 "--loop-batch", "32", "--loop-envs", "8", "--loop-frames", "64",
                 "--set", "algo.policy_delay=3"]) == 0  # a key of the algorithm asked for alone
    out = capsys.readouterr().out
    env, *trains = out.split("\ntrain on cpu, batch ")
    rows = _table(env)[2:]
    assert [(r[0], int(r[1])) for r in rows] == [
        ("gymnasium loop", 1), ("torchrl fused eager", 4), ("torchrl fused eager", 8),
        ("torchrl unfused eager", 8), ("simulator only, eager", 8)]
    assert [t.split(",")[0] for t in trains] == ["16", "32"]
    for text, loop in zip(trains, (False, True), strict=True):
        table = _table(text)
        for r in table[2:]:
            cols = dict(zip(table[0], r, strict=True))
            assert float(cols["update upd/s"].replace(",", "")) > 0 and float(cols["x floor"]) > 0
            assert (cols["loop upd/s"] != "n/a") == loop, (text, r)
            assert cols["SB3 upd/s"] == cols["x SB3"] == "n/a"
        assert [r[:2] for r in table[2:]] == [["td3", text.split(",")[0]]]


def test_update_rows_build_the_floor_on_the_configs_device(monkeypatch):
    """On a GPU both sides of ``x floor`` run there: the floor and its batch get the config's
    device (a floor class and a batch that need it, so a call without it fails)."""
    import buv.bench.floor as floor_module
    from buv.bench.train import LOOP_OVERRIDES, train_config, update_rows

    seen = {}
    real_floor, real_batch = floor_module.FLOORS["ddpg"], floor_module.random_batch

    def floor(algo, target, model, device):
        seen["floor"] = device
        return real_floor(algo, target, model, device)

    def batch(batch_size, model, generator, device):
        seen["batch"] = device
        return real_batch(batch_size, model, generator, device)

    monkeypatch.setitem(floor_module.FLOORS, "ddpg", floor)
    monkeypatch.setattr(floor_module, "random_batch", batch)
    cfg = train_config("ddpg", [*LOOP_OVERRIDES, "algo.batch_size=16"])
    rates = update_rows(cfg, 0.01, 64)
    assert seen == {"floor": cfg.device, "batch": cfg.device} and rates["floor"] > 0


@pytest.mark.parametrize("argv", [["env", "--sizes", "0"], ["env", "--budget", "-1"], ["nope"],
                                  ["train", "--seconds", "0"], ["train", "--algos", "nope"],
                                  ["solve", "--frames", "0"], ["env", "--device", "tpu"],
                                  ["scale", "--device", "cpu", "--batches", "0"],
                                  ["scale", "--device", "cpu", "--seconds", "0"],
                                  ["scale", "--device", "cpu", "--loop-batch", "-1"]])
def test_bench_rejects_bad_arguments(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_bench_refuses_a_replay_this_torch_cannot_build_before_measuring(monkeypatch, capsys):
    import buv.training.machine as machine

    monkeypatch.setattr(machine, "prioritized_replay_loads", lambda: False)
    tiny = ["--seconds", "0.01", "--loop-frames", "64", "--algos", "ddpg"]  # quick if not refused
    for argv in (["train", "--no-sb3", *tiny, "--pairs", "1", "--set", "collector.init_frames=64"],
                 ["scale", "--device", "cpu", *tiny, "--sizes", "4", "--compile", "--budget", "50",
                  "--batches", "16", "--loop-envs", "8"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr()
        assert "replay=prioritized is not allowed here" in err.err and "|" not in err.out, argv


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_bench_scale_without_a_gpu_says_so_before_measuring(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["scale"])  # --device cuda by default
    assert exc.value.code == 2
    err = capsys.readouterr()
    assert "device='cuda' is not allowed here: torch sees no CUDA GPU" in err.err
    assert "vehicle-steps" not in err.out  # nothing measured
