"""Raw results in the repo (``buv.experiments.results``) and the tests behind the verdicts
(``buv.report.stats``): a tiny real sweep collected with its held-out test, the relabel check, the
report's held-out section, the permutation / bootstrap / log-rank tests on known data, and every
committed ``docs/results/<experiment>/report.md`` recomputed from the committed raw results."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT

from buv.experiments.results import ResultsError, check_relabel, collect, finished_runs, main
from buv.report import ReportConfig, build_report
from buv.report.stats import difference, logrank_p, permutation_p

RESULTS = ROOT / "docs" / "results"
TRAINING_RESULTS = sorted(p.parent for p in RESULTS.glob("*/report.md")
                          if not (p.parent / "study.json").is_file()) if RESULTS.is_dir() else []


# --- the statistics -------------------------------------------------------------------------------
def test_permutation_p_is_exact_for_five_against_five_seeds():
    # fully separated groups: only the observed split and its mirror are as extreme: 2 of C(10,5)
    assert permutation_p([1.0, 1.1, 1.2, 1.3, 1.4], [0.0, 0.1, 0.2, 0.3, 0.4]) == pytest.approx(2 / 252)
    assert permutation_p([1, 2, 3], [1, 2, 3]) == 1.0
    assert math.isnan(permutation_p([], [1.0])) and math.isnan(permutation_p([math.nan], [1.0]))


def test_permutation_p_samples_large_groups_deterministically():
    rng = np.random.default_rng(0)
    x, y = rng.normal(0, 1, 30), rng.normal(0, 1, 30)  # C(60, 30) splits: sampled
    p = permutation_p(x, y, reps=2000, seed=3)
    assert p == permutation_p(x, y, reps=2000, seed=3) and 0.05 < p <= 1.0
    assert permutation_p(x + 3.0, y, reps=2000) == pytest.approx(1 / 2001)  # never as extreme


def test_difference_has_the_mean_gap_a_bootstrap_ci_and_p():
    d = difference([0.9, 1.0, 1.0, 0.8, 1.0], [0.2, 0.4, 0.1, 0.5, 0.3], reps=2000)
    assert d.value == pytest.approx(0.64) and d.low <= 0.64 <= d.high and d.low > 0
    assert d.p == pytest.approx(2 / 252) and (d.n_x, d.n_y) == (5, 5)
    censored = difference([1.0, math.nan, 2.0], [1.0, 2.0])  # a censored run is left out
    assert censored.n_x == 2 and censored.value == pytest.approx(0.0)
    assert difference([1.0], [2.0]).fmt() == "-1.00"  # one run each: no CI, still a value


def test_logrank_tells_censored_arms_apart():
    fast = ([10, 20, 30, 40, 50], [True] * 5)
    never = ([100] * 5, [False] * 5)
    assert logrank_p(fast, never) < 0.01
    assert logrank_p(fast, fast) > 0.9
    assert math.isnan(logrank_p(never, never))


# --- collecting a sweep ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def collected(tmp_path_factory, tiny_sweep):
    out = tmp_path_factory.mktemp("results") / "tiny"
    collect([tiny_sweep], out, test_starts=8)
    return tiny_sweep, out


def test_collect_copies_the_small_outputs_and_tests_best_pt(collected):
    sweep, out = collected
    dirs = sorted(p.name for p in out.iterdir())
    assert dirs == [f"{sweep.name}-{i}" for i in range(4)]
    for d in out.iterdir():
        assert (d / "metrics.csv").read_bytes() == (sweep / d.name.split("-")[-1] / "metrics.csv").read_bytes()
        assert (d / ".hydra" / "config.yaml").is_file() and (d / ".hydra" / "overrides.yaml").is_file()
        assert not list(d.rglob("*.pt"))  # no checkpoints in the repo
        import json

        cond = json.loads((d / "test" / "metrics.json").read_text())["conditions"]["static"]
        assert set(cond["test"]) >= {"pid"} and len(cond["test"]) == 2
        assert all(s["episodes"] == 8 for s in cond["test"].values())
        assert all(s["episodes"] == 4 for s in cond["starts"].values())  # the paper's four


def test_the_report_gives_the_held_out_test_and_its_differences(collected, tmp_path):
    _, out = collected
    res = build_report(out, ReportConfig(n_resamples=200, out_dir=tmp_path))
    md = (tmp_path / "report.md").read_text()
    assert "## Held-out test of the kept policy (best.pt)" in md
    assert "### Differences on the held-out test" in md
    assert set(res["held_out"]) == {"supervision=pid", "supervision=none"}
    h = res["held_out"]["supervision=pid"]
    assert h["seeds"] == [0, 1] and h["episodes"] == 16 and h["paper_starts"] == 8
    diff = res["held_out_difference"]["supervision=pid - supervision=none"]["success_rate"]
    assert diff["n_x"] == diff["n_y"] == 2


def test_where_filters_and_relabel_is_checked(tiny_sweep, tmp_path):
    out = tmp_path / "r"
    collect([tiny_sweep], out, where=["supervision=pid"], test_starts=4)
    assert len(list(out.iterdir())) == 2
    ov = yaml.safe_load((tiny_sweep / "0" / ".hydra" / "overrides.yaml").read_text())
    same = [o for o in ov if not o.startswith("seed=")]
    collect([tiny_sweep], tmp_path / "same", where=["supervision=pid"], relabel=same, test_starts=4)
    for d in (tmp_path / "same").iterdir():
        src = yaml.safe_load((d / "source.yaml").read_text())
        run_ov = yaml.safe_load((Path(src["run"]) / ".hydra" / "overrides.yaml").read_text())
        assert src["overrides"] == run_ov and "supervision=pid" in run_ov
        new_ov = yaml.safe_load((d / ".hydra" / "overrides.yaml").read_text())
        assert sorted(new_ov) == sorted(run_ov)  # relabelled to the same overrides, seed kept
    other = [("supervision=none" if o == "supervision=pid" else o) for o in same]
    with pytest.raises(ResultsError, match="supervision.enabled"):
        collect([tiny_sweep], tmp_path / "bad", where=["supervision=pid"], relabel=other)


def test_a_stopped_run_is_not_collected(tiny_sweep, tmp_path, caplog):
    import shutil

    sweep = tmp_path / "sweep"
    shutil.copytree(tiny_sweep, sweep)
    csv = sweep / "1" / "metrics.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:2]) + "\n")  # its first row only: a run stopped early
    assert finished_runs(sweep) == [sweep / "0", sweep / "2", sweep / "3"]
    assert "stopped at" in caplog.text and "resume it first" in caplog.text


def test_bad_input_is_refused_before_work(tmp_path, capsys):
    assert main([str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2
    assert "no finished runs" in capsys.readouterr().err
    assert main([str(tmp_path / "empty"), "--out", str(tmp_path / "o"), "--test-starts", "0"]) == 2


# --- the committed results ------------------------------------------------------------------------
@pytest.mark.parametrize("exp", TRAINING_RESULTS, ids=lambda p: p.name)
def test_committed_report_is_recomputed_from_the_raw_results(exp: Path, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    rel = exp.relative_to(ROOT)
    build_report(rel, ReportConfig(out_dir=tmp_path))
    assert (tmp_path / "report.md").read_text() == (exp / "report.md").read_text()


def _committed_configs() -> dict[tuple[str, ...], list[Path]]:
    """The committed runs by their overrides less the seed: one training configuration each."""
    groups: dict[tuple[str, ...], list[Path]] = {}
    for f in sorted(RESULTS.glob("*/*/.hydra/overrides.yaml")) if RESULTS.is_dir() else []:
        seedless = tuple(str(o) for o in yaml.safe_load(f.read_text()) if not str(o).startswith("seed="))
        groups.setdefault(seedless, []).append(f.parents[1])
    return groups


COMMITTED = _committed_configs()


@pytest.mark.parametrize("overrides", list(COMMITTED), ids=" ".join)
def test_every_committed_run_composes_from_its_overrides_to_the_config_it_trained(overrides):
    """The presets and defaults as they are now still give each committed run the configuration
    it was trained with (``--relabel``'s check, on one run of each configuration; its other seeds'
    configs differ from it in the seed alone): a default moved or a preset trimmed cannot
    silently change what docs/results/ reports on."""
    first, *others = COMMITTED[overrides]
    check_relabel(first, list(overrides))

    def seedless(run: Path) -> dict:
        cfg = yaml.safe_load((run / ".hydra" / "config.yaml").read_text())
        cfg.pop("seed")
        return cfg

    for run in others:
        assert seedless(run) == seedless(first), run


def test_there_are_committed_results_to_recompute():
    assert {p.name for p in TRAINING_RESULTS} >= {"fig7", "table2"}


def test_iqm_is_rliables_trimmed_mean():
    from scipy.stats import trim_mean

    from buv.report.stats import iqm

    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 4, 5, 8, 33):
        x = rng.normal(size=(n, 1))
        assert iqm(x) == pytest.approx(trim_mean(x, 0.25, axis=None), abs=1e-12)
    assert iqm(np.array([0.0, 1.0, 1.0, 1.0, 100.0])) == 1.0  # the outlier is cut
