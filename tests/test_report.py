"""``python -m buv.report``: numbers against a hand computation on synthetic run dirs (mimicking
``buv.training.logging``'s metrics.csv and Hydra's .hydra/ files), a tiny sweep made by the real
train command, the figures and the errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_png, run_m, synthetic_sweep, wall_rate

from buv.report import ReportConfig, ReportError, build_report, find_runs
from buv.report.cli import main
from buv.report.stats import aggregate, km_median, probability_of_improvement


def test_report_numbers_match_a_hand_computation(tmp_path):
    sweep = synthetic_sweep(tmp_path / "sweep")
    res = build_report(sweep, ReportConfig(n_resamples=2000, last_k=1))
    assert res["runs"] == 8
    assert set(res["groups"]) == {"supervision=pid", "supervision=none"}
    g = res["groups"]["supervision=pid"]
    assert g["seeds"] == [0, 1, 2, 3]
    rewards = np.array([10.0, 12.0, 14.0, 30.0])
    rew = g["eval/cumulative_reward"]
    assert rew["values"] == list(rewards)
    assert rew["mean"]["value"] == pytest.approx(rewards.mean())  # 16.5
    assert rew["iqm"]["value"] == pytest.approx(np.sort(rewards)[1:3].mean())  # 13.0
    lo, hi = rew["mean"]["low"], rew["mean"]["high"]
    assert rewards.min() <= lo < rewards.mean() < hi <= rewards.max()
    # a percentile bootstrap of the mean (scipy's) gives about the same interval
    from scipy.stats import bootstrap

    ref = bootstrap((rewards,), np.mean, n_resamples=2000, method="percentile",
                    rng=np.random.default_rng(0)).confidence_interval
    assert lo == pytest.approx(ref.low, abs=1.5) and hi == pytest.approx(ref.high, abs=1.5)
    succ = g["eval/success_rate"]["mean"]["value"]
    assert succ == pytest.approx(np.mean([1.0, 0.9, 1.0, 0.95]))
    steps = g["eval/control_steps"]
    assert steps["mean"]["value"] == pytest.approx(34.0) and steps["mean"]["n"] == 3  # censored out
    assert steps["reached"] == 3 and steps["runs"] == 4

    # probability of improvement of the final success, by hand over the 4 x 4 pairs
    x, y = np.array([1.0, 0.9, 1.0, 0.95]), np.array([1.0, 0.9, 1.0, 0.5])
    p_hand = ((x[:, None] > y[None]) + 0.5 * (x[:, None] == y[None])).mean()
    p = res["improvement"]["supervision=pid > supervision=none"]
    assert p["value"] == pytest.approx(p_hand) and p["low"] <= p["value"] <= p["high"]

    # frames to 90% success: every supervised run reached it; one unsupervised run is censored
    t_sup, t_no = res["threshold"]["ddpg/pid"], res["threshold"]["ddpg/none"]
    assert t_sup["frames"] == [3000, 3000, 4000, 9000] and all(t_sup["reached"])
    assert t_sup["median"]["value"] == 3000.0  # S(3000) = 2/4: the first time S <= 1/2
    walls = [f * wall_rate(s) for s, f in enumerate([3000, 3000, 4000, 9000])]
    assert t_sup["wall_time"] == pytest.approx(walls)
    assert t_no["frames"] == [6000, 8000, 10000, 10000]  # the censored one at its last evaluation
    assert t_no["reached"] == [True, True, True, False]
    assert t_no["median"]["value"] == 8000.0  # S: 3/4 after 6000, 1/2 after 8000
    sp = res["speedup"]["ddpg"]
    assert sp["value"] == pytest.approx(8000.0 / 3000.0)
    assert sp["low"] <= sp["value"] <= sp["high"]

    md = (sweep / "report.md").read_text()
    assert "| supervision=pid | 4 | 10000 |" in md
    assert "16.50 [" in md and "13.00 [" in md
    assert "34.0 [" in md and "(3/4 runs)" in md
    assert "| ddpg | yes | 4/4 | 3000 [" in md and "| ddpg | no | 3/4 | 8000 [" in md
    assert "| ddpg | 2.67 [" in md
    assert "| supervision=pid | supervision=none | " in md
    for name in res["figures"]:
        check_png(sweep / name)
    assert set(res["figures"]) == {"learning_curves_frames.png", "learning_curves_wall_time.png",
                                   "final_scores.png", "performance_profile.png"}
    # deterministic (rliable's bootstrap reads numpy's global RNG: seeded, then restored)
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    again = build_report(sweep, ReportConfig(n_resamples=2000, last_k=1, out_dir=tmp_path / "again"))
    assert again["groups"] == res["groups"] and again["improvement"] == res["improvement"]
    assert (np.random.get_state()[1] == before).all()


def test_final_scores_average_the_last_k_evaluations(tmp_path):
    sweep = synthetic_sweep(tmp_path / "sweep")
    res = build_report(sweep, ReportConfig(n_resamples=200, last_k=3))
    g = res["groups"]["supervision=pid"]
    # reward: 0, 0, then the final value; control steps: 40, 40, then the final (NaN left out)
    assert g["eval/cumulative_reward"]["values"] == pytest.approx([10 / 3, 4.0, 14 / 3, 10.0])
    assert g["eval/control_steps"]["values"] == pytest.approx([110 / 3, 112 / 3, 40.0, 40.0])
    assert g["eval/control_steps"]["reached"] == 4


def test_kaplan_meier_median_against_scipy_and_censoring():
    from scipy.stats import CensoredData, ecdf

    times, seen = [6000, 8000, 10000, 10000], [True, True, True, False]
    m = km_median(times, seen)
    sf = ecdf(CensoredData(uncensored=[6000, 8000, 10000], right=[10000])).sf
    assert list(sf.probabilities) == [0.75, 0.5, 0.25]
    assert m.value == 8000 and m.observed == 3 and m.n == 4 and m.low <= 8000
    few = km_median([4000, 10000, 10000, 10000], [True, False, False, False])
    assert np.isnan(few.value) and few.fmt() == "not reached (> 10000)"  # never averaged away
    assert km_median([5000, 7000], [False, False]).fmt() == "not reached (> 7000)"


def test_aggregate_and_improvement_edge_cases():
    est = aggregate({"one": [5.0], "none": [float("nan")], "two": [1.0, 3.0]}, reps=200)
    assert est["one"]["mean"].value == 5.0 and est["one"]["mean"].fmt() == "5.00 (n=1)"
    assert est["none"]["mean"].fmt() == "-"
    assert est["two"]["mean"].value == 2.0 and est["two"]["mean"].n == 2
    same = probability_of_improvement([1.0, 1.0], [1.0, 1.0], reps=200)
    assert same.value == 0.5
    better = probability_of_improvement([2.0, 3.0], [0.0, 1.0], reps=200)
    assert better.value == 1.0


def test_figure_format_titles_and_markers(tmp_path):
    sweep = synthetic_sweep(tmp_path / "sweep")
    res = build_report(sweep, ReportConfig(n_resamples=100, format="svg", out_dir=tmp_path / "svg"))
    assert set(res["figures"]) == {"learning_curves_frames.svg", "learning_curves_wall_time.svg",
                                   "final_scores.svg", "performance_profile.svg"}
    curves = (tmp_path / "svg" / "learning_curves_frames.svg").read_text()
    assert curves.lstrip().startswith("<?xml") and "<use" in curves  # 10 points: markers drawn
    for name in res["figures"]:
        text = (tmp_path / "svg" / name).read_text()
        assert "Fig." not in text and "style" not in text.split("</metadata>")[-1].split(">")[0]
    pdf = build_report(sweep, ReportConfig(n_resamples=100, format="pdf", titles=True,
                                           out_dir=tmp_path / "pdf"))
    for name in pdf["figures"]:
        assert (tmp_path / "pdf" / name).read_bytes()[:5] == b"%PDF-"
    with pytest.raises(ReportError, match="format='jpg' is not allowed"):
        build_report(sweep, ReportConfig(format="jpg"))
    with pytest.raises(ReportError, match="last_k=0"):
        build_report(sweep, ReportConfig(last_k=0))


def test_groups_from_config_without_overrides(tmp_path):
    sweep = synthetic_sweep(tmp_path / "sweep", overrides=False)
    runs = find_runs(sweep)
    assert {r.group for r in runs} == {"supervision.enabled=True supervision.pro0=1.0",
                                       "supervision.enabled=False supervision.pro0=0.0"}


def test_a_key_added_since_a_run_takes_its_default_and_does_not_split_tasks(tmp_path):
    """Runs made before an option existed lack its key: ``defaults`` (the command passes the
    schema's defaults) fills it, so old and new runs at the default share a task, and a
    new run off the default is still told apart."""
    import yaml

    sweep = synthetic_sweep(tmp_path / "sweep")
    for job in (0, 1):  # two newer runs: the key written at its default
        f = sweep / str(job) / ".hydra" / "config.yaml"
        cfg = yaml.safe_load(f.read_text())
        cfg["env"]["residual"] = {"penalty": 0.0}
        f.write_text(yaml.safe_dump(cfg))
    defaults = {"env": {"residual": {"penalty": 0.0}, "task": {"max_steps": 200}}}
    assert {r.task for r in find_runs(sweep)} == {"residual.penalty=0.0", "residual.penalty=None"}
    assert {r.task for r in find_runs(sweep, defaults)} == {""}
    assert all(r.config["env.residual.penalty"] == 0.0 for r in find_runs(sweep, defaults))
    f = sweep / "0" / ".hydra" / "config.yaml"
    f.write_text(f.read_text().replace("penalty: 0.0", "penalty: 1.0"))
    tasks = [r.task for r in find_runs(sweep, defaults)]
    assert tasks[0] == "residual.penalty=1.0" and set(tasks[1:]) == {"residual.penalty=0.0"}


def test_bad_sweep_dirs(tmp_path, capsys):
    with pytest.raises(ReportError, match="does not exist"):
        build_report(tmp_path / "nope")
    empty = tmp_path / "empty"
    (empty / "0").mkdir(parents=True)
    with pytest.raises(ReportError, match="no runs found under"):
        build_report(empty)
    no_eval = tmp_path / "no_eval" / "0"
    (no_eval / ".hydra").mkdir(parents=True)
    (no_eval / ".hydra" / "config.yaml").write_text("seed: 0\n")
    (no_eval / "metrics.csv").write_text("frames,train/episode_reward\n128,-1.0\n")
    with pytest.raises(ReportError, match="no evaluation rows"):
        build_report(no_eval.parent)
    assert main([str(empty)]) == 2
    assert "report error: no runs found" in capsys.readouterr().err


def test_report_on_a_real_sweep(tiny_sweep, tmp_path):
    sweep = tiny_sweep
    proc = run_m("buv.report", str(sweep), "--out", str(tmp_path), "--resamples", "500")
    assert proc.returncode == 0, proc.stderr[-3000:]
    md = (tmp_path / "report.md").read_text()
    assert "| supervision=pid | 2 |" in md and "| supervision=none | 2 |" in md
    assert "## Frames to `eval/success_rate` >= 0.9" in md
    assert "## Probability of improvement" in md
    for name in ("learning_curves_frames.png", "learning_curves_wall_time.png",
                 "final_scores.png", "performance_profile.png"):
        check_png(tmp_path / name)
    res = build_report(sweep, ReportConfig(n_resamples=200, out_dir=tmp_path / "again"))
    assert {r: g["seeds"] for r, g in res["groups"].items()} == {
        "supervision=pid": [0, 1], "supervision=none": [0, 1]}
    assert set(res["threshold"]) == {"ddpg/pid", "ddpg/none"}
