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

from buv.config import schema_defaults
from buv.experiments.results import ResultsError, check_relabel, collect, finished_runs, main
from buv.report import ReportConfig, build_report
from buv.report.stats import (
    clopper_pearson,
    difference,
    fisher_p,
    holm,
    logrank_p,
    permutation_p,
    shift_interval,
)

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


def test_difference_has_the_mean_gap_a_permutation_interval_and_p():
    d = difference([0.9, 1.0, 1.0, 0.8, 1.0], [0.2, 0.4, 0.1, 0.5, 0.3])
    assert d.value == pytest.approx(0.64) and d.low <= 0.64 <= d.high and d.low > 0
    assert d.p == pytest.approx(2 / 252) and (d.n_x, d.n_y) == (5, 5)
    censored = difference([1.0, math.nan, 2.0], [1.0, 2.0])  # a censored run is left out
    assert censored.n_x == 2 and censored.value == pytest.approx(0.0)
    assert difference([1.0], [2.0]).fmt() == "-1.00"  # one run each: no interval, still a value
    assert difference([1.0, 2.0], [3.0, 4.0]).fmt() == "-2.00 [-inf, inf]"  # p >= 1/3 for any shift
    same = difference([1.0] * 5, [1.0] * 5)
    assert (same.low, same.high, same.p) == (0.0, 0.0, 1.0)


def test_the_permutation_interval_is_the_set_of_shifts_the_test_keeps():
    x, y = np.array([0.9, 1.0, 1.0, 0.8, 1.0]), np.array([0.2, 0.4, 0.1, 0.5, 0.3])
    lo, hi = shift_interval(x, y)
    eps = 1e-6
    assert permutation_p(x - (lo + eps), y) > 0.05 >= permutation_p(x - (lo - eps), y)
    assert permutation_p(x - (hi - eps), y) > 0.05 >= permutation_p(x - (hi + eps), y)
    assert shift_interval(x, y) == (lo, hi)  # exact: no draw at all
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 30), rng.normal(0.5, 1, 30)  # sampled relabellings: like the t interval
    from scipy.stats import ttest_ind

    t = ttest_ind(a, b).confidence_interval()
    assert shift_interval(a, b, reps=4000) == pytest.approx((t.low, t.high), abs=0.05)
    assert shift_interval(a, b, reps=4000, seed=1) == shift_interval(a, b, reps=4000, seed=1)


def test_the_permutation_interval_covers_at_five_seeds():
    """Exact under a shift model: over 300 draws of 5 against 5 normal seeds it covers the true
    shift about 95% of the time (a percentile bootstrap of the same data covers ~88%)."""
    rng = np.random.default_rng(1)
    covered = 0
    for _ in range(300):
        lo, hi = shift_interval(rng.normal(1.0, 1.0, 5), rng.normal(0.0, 1.0, 5))
        covered += lo <= 1.0 <= hi
    assert 0.92 <= covered / 300 <= 0.99


def test_logrank_p_is_the_exact_permutation_log_rank_test():
    # by hand: 2 against 2 runs, 6 relabellings; chi2 of {1,2} vs {3,4} is 2.88, the largest with
    # its mirror: p = 2/6; {1,3} vs {2,4} has chi2 0.615, exceeded or matched by 4 of the 6
    assert logrank_p(([1, 2], [True] * 2), ([3, 4], [True] * 2)) == pytest.approx(1 / 3)
    assert logrank_p(([1, 3], [True] * 2), ([2, 4], [True] * 2)) == pytest.approx(2 / 3)
    fast = ([10, 20, 30, 40, 50], [True] * 5)
    never = ([100] * 5, [False] * 5)
    assert logrank_p(fast, never) == pytest.approx(2 / 252)  # the floor of 5 against 5 runs
    assert logrank_p(fast, fast) == 1.0
    assert math.isnan(logrank_p(never, never))
    # many runs: sampled relabellings, seeded, close to the large-sample chi-square
    from scipy.stats import CensoredData, logrank

    rng = np.random.default_rng(0)
    tx, ty = rng.exponential(1.0, 40), rng.exponential(1.6, 40)
    ex, ey = tx < 2, ty < 2
    tx, ty = np.minimum(tx, 2), np.minimum(ty, 2)
    p = logrank_p((tx, ex), (ty, ey), reps=4000, seed=2)
    assert p == logrank_p((tx, ex), (ty, ey), reps=4000, seed=2)
    ref = logrank(CensoredData(uncensored=tx[ex], right=tx[~ex]),
                  CensoredData(uncensored=ty[ey], right=ty[~ey])).pvalue
    assert p == pytest.approx(ref, abs=0.02)


def test_holm_adjusts_a_known_family():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> monotone 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    adjusted = holm([0.01, math.nan, 0.5])  # NaN is not a test: m = 2
    assert adjusted[0] == pytest.approx(0.02) and math.isnan(adjusted[1]) and adjusted[2] == 0.5
    assert holm([0.6, 0.9]) == [1.0, 1.0] and holm([]) == []


def test_exact_proportion_interval_and_fisher_against_known_values():
    """Clopper-Pearson at a handful of runs (1 of 5: 0.0051-0.7164; 0 of 5: 0-0.5218, i.e.
    1 - 0.025^(1/5)), Fisher's exact two-sided p (5 of 5 against 0 of 5: 2 / C(10, 5) = 2/252)."""
    assert clopper_pearson(1, 5) == pytest.approx((0.00505, 0.71642), abs=1e-5)
    assert clopper_pearson(0, 5) == pytest.approx((0.0, 1 - 0.025 ** 0.2))
    assert clopper_pearson(5, 5) == pytest.approx((0.025 ** 0.2, 1.0))
    for k in range(16):
        lo, hi = clopper_pearson(k, 15)
        assert lo <= k / 15 <= hi
    assert fisher_p(5, 5, 0, 5) == pytest.approx(2 / 252)
    assert fisher_p(1, 5, 0, 5) == 1.0
    with pytest.raises(ValueError, match="k=6, n=5"):
        clopper_pearson(6, 5)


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
    build_report(rel, ReportConfig(out_dir=tmp_path, defaults=schema_defaults()))
    assert (tmp_path / "report.md").read_text() == (exp / "report.md").read_text()


def _committed_configurations() -> dict[str, list[Path]]:
    """The committed training runs, by experiment and overrides less seed (one configuration)."""
    out: dict[str, list[Path]] = {}
    for exp in TRAINING_RESULTS:
        for f in sorted(exp.glob("*/.hydra/overrides.yaml")):
            own = [o for o in yaml.safe_load(f.read_text()) if not o.startswith("seed=")]
            out.setdefault(f"{exp.name}: {' '.join(own)}", []).append(f.parent.parent)
    return out


COMMITTED = _committed_configurations()


@pytest.mark.parametrize("key", list(COMMITTED))
def test_every_committed_run_is_the_configuration_it_is_filed_under(key: str):
    """Its overrides compose, under today's presets, to the config it was trained with: a run of a
    preset redefined since (methods 4 and 5 before method 3's periods) cannot pass as the new one.
    One composition per configuration; its other seeds must differ from the first in seed only."""
    from buv.experiments.results import _resolved

    first, *others = COMMITTED[key]
    check_relabel(first, key.split(": ", 1)[1].split())

    def config(run: Path) -> dict:  # through the schema: a key added since reads its default
        cfg = _resolved(yaml.safe_load((run / ".hydra" / "config.yaml").read_text()))
        return {k: v for k, v in cfg.items() if k != "seed"}

    for run in others:
        assert config(run) == config(first), run


def test_committed_claims_are_recomputed_from_the_raw_results(monkeypatch):
    """docs/results/claims.md is what ``python -m buv.report.claims docs/results`` prints, and
    docs/results.md carries that table verbatim."""
    from buv.report.claims import build_claims

    monkeypatch.chdir(ROOT)
    table = build_claims("docs/results")
    assert table == (RESULTS / "claims.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) >= 12
    assert "\n".join(rows) in (ROOT / "docs" / "results.md").read_text()


def test_the_budget_row_names_exactly_the_verdicts_that_changed_from_its_180k_row():
    """The 1.2M-frame rerun's row (``fig7_1200k/``) restates its 180k row's verdicts and lists an
    endpoint as changed exactly when its own verdict differs."""
    rows = {r.split(" | ")[0].lstrip("| "): r.split(" | ") for r in
            (RESULTS / "claims.md").read_text().splitlines() if r.startswith("| ") and "---" not in r}
    budget = next(r for r in rows.values() if "at the paper's budget" in r[1])
    key = budget[2].split("as row ")[1].split(" ")[0]
    short = rows[key]

    def verdicts(text: str) -> dict[str, str]:  # "faster: x; reward: y; steps: z. ..." -> dict
        return dict(part.split(": ", 1) for part in text.split(". ")[0].split("; "))

    mine, was = verdicts(budget[7]), verdicts(short[7])
    assert set(mine) == set(was) == {"faster", "reward", "steps"}
    note = budget[7].split(f"At 180k frames (row {key}): ", 1)[1]
    assert verdicts(note.split("; changed with")[0].split("; no verdict")[0]) == was
    changed = [k for k in mine if mine[k] != was[k]]
    assert (f"changed with the budget: {', '.join(changed)}" if changed
            else "no verdict changed with the budget") in note


def test_a_claim_verdict_is_its_adjusted_test_in_the_papers_direction(tmp_path, capsys):
    from buv.report.claims import Claim, Endpoint, main

    def verdict(value, want, p=math.nan, low=math.nan, high=math.nan, family=1):
        e = Endpoint("x", "", value, want, p, low, high)
        Claim("k", "", "", "", [e] + [Endpoint("y", "", 0.0, 1, 1.0)] * (family - 1)).adjust()
        return e.verdict()

    assert verdict(-6.0, -1, p=0.008) == "**supported**"
    assert verdict(-6.0, +1, p=0.008) == "**contradicted**"
    assert verdict(-6.0, -1, p=0.008, family=8) == "not separated"  # Holm: 8 x 0.008 = 0.063
    assert verdict(-6.0, -1, p=0.06) == "not separated"
    assert verdict(-0.4, +1, low=-0.6, high=-0.1) == "**contradicted**"  # an interval-only row
    assert verdict(1.2, -1, low=-0.6, high=2.5) == "not separated"
    assert main([str(tmp_path)]) == 2 and "no fig7/" in capsys.readouterr().err


def test_there_are_committed_results_to_recompute():
    assert {p.name for p in TRAINING_RESULTS} >= {"fig7", "table2"}
    assert {p.relative_to(RESULTS).as_posix() for p in STUDY_RESULTS} >= {"table3", "gompertz"}


# the evaluation-only studies (Table III, Gompertz, Section VII): study.json + episodes.csv
STUDY_RESULTS = sorted(p.parent for p in RESULTS.rglob("study.json")) if RESULTS.is_dir() else []


@pytest.mark.parametrize("study", STUDY_RESULTS, ids=lambda p: p.relative_to(RESULTS).as_posix())
def test_committed_study_table_is_recomputed_from_its_episodes(study: Path):
    """Each committed study's table.md is what ``python -m buv.report <study dir>`` writes from its
    episodes.csv and study.json alone (no rollout is rerun)."""
    from buv.experiments.studies import TABLE_FILE, report_study

    assert report_study(study) == (study / TABLE_FILE).read_text()


def test_iqm_is_rliables_trimmed_mean():
    from scipy.stats import trim_mean

    from buv.report.stats import iqm

    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 4, 5, 8, 33):
        x = rng.normal(size=(n, 1))
        assert iqm(x) == pytest.approx(trim_mean(x, 0.25, axis=None), abs=1e-12)
    assert iqm(np.array([0.0, 1.0, 1.0, 1.0, 100.0])) == 1.0  # the outlier is cut
