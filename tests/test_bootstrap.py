"""``buv.report.bootstrap`` and the statistics built on it give rliable's and scipy's numbers to
the last bit: the same resamples from the same seeded stream, the same percentile intervals, the
same Kaplan-Meier medians (the committed reports, recomputed in tests/test_results.py, depend on
it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from buv.report import stats
from buv.report.bootstrap import interval_estimates, seeded_numpy_global

pytest.importorskip("rliable")


def _rliable(scores: dict, fn, reps: int, name: str):
    from rliable import library as rly

    with seeded_numpy_global(0, name):
        return rly.get_interval_estimates(scores, fn, reps=reps)


@pytest.mark.parametrize("n", [(1, 1), (2, 5), (5, 5), (10, 3), (15, 9)])
def test_intervals_are_rliables(n):
    from rliable import metrics

    rng = np.random.default_rng(sum(n))
    a, b = (np.round(rng.normal(size=(k, 1)), 1) for k in n)  # rounded: ties
    ys = rng.normal(size=(max(n[0], 2), 13))
    ys[rng.random(ys.shape) < 0.2] = np.nan

    def mean_iqm(x):
        return np.array([metrics.aggregate_mean(x), stats.iqm(x)])

    ref_p, ref_ci = _rliable({"a": a, "b": b}, mean_iqm, 500, "report.aggregate")
    got = stats.aggregate({"a": a.ravel(), "b": b.ravel()}, reps=500)
    for g, x in (("a", a), ("b", b)):
        for i, k in enumerate(("mean", "iqm")):
            e = got[g][k]
            assert e.value == ref_p[g][i]
            if x.shape[0] > 1:
                assert (e.low, e.high) == (ref_ci[g][0][i], ref_ci[g][1][i])

    ref_p, ref_ci = _rliable({"pair": (a, b)}, metrics.probability_of_improvement, 300,
                             "report.improvement")
    e = stats.probability_of_improvement(a.ravel(), b.ravel(), reps=300)
    assert e.value == float(np.ravel(ref_p["pair"])[0])
    if min(n) > 1:
        assert (e.low, e.high) == tuple(np.ravel(ref_ci["pair"]))

    _, ref_ci = _rliable({"c": ys}, lambda x: np.nanmean(x, axis=0), 200, "report.band")
    _, low, high = stats.pointwise_band(ys, reps=200)
    np.testing.assert_array_equal(np.stack([low, high]), ref_ci["c"])

    from rliable import library as rly

    taus = np.linspace(-2, 2, 9)
    with seeded_numpy_global(0, "report.profile"):
        ref_prof, ref_cis = rly.create_performance_profile({"a": a, "b": b}, taus, reps=300)
    got = stats.performance_profile({"a": a.ravel(), "b": b.ravel()}, taus, reps=300)
    for g in "ab":
        np.testing.assert_array_equal(got[g][0], ref_prof[g])
        np.testing.assert_array_equal(np.stack(got[g][1:]), np.stack(ref_cis[g]))


def test_interval_estimates_take_a_resample_axis_and_restore_numpys_state():
    state = np.random.get_state()[1].copy()
    x = np.arange(6.0)[:, None]
    points, cis = interval_estimates({"x": x}, lambda s: s.mean(axis=(1, 2))[:, None], 100, 0, "t")
    assert points["x"].tolist() == [2.5]
    assert cis["x"].shape == (2, 1) and 0 <= cis["x"][0, 0] < 2.5 < cis["x"][1, 0] <= 5
    np.testing.assert_array_equal(np.random.get_state()[1], state)
    again = interval_estimates({"x": x}, lambda s: s.mean(axis=(1, 2))[:, None], 100, 0, "t")
    np.testing.assert_array_equal(again[1]["x"], cis["x"])  # seeded: the same numbers


@pytest.mark.parametrize("m", [1, 2, 5, 10])
def test_kaplan_meier_medians_of_resamples_are_scipys(m):
    from scipy.stats import CensoredData, ecdf

    def scipy_median(t, e):
        if not e.any():
            return math.inf
        sf = ecdf(CensoredData(uncensored=t[e], right=t[~e])).sf
        hit = np.flatnonzero(sf.probabilities <= 0.5 + 1e-12)
        return float(sf.quantiles[hit[0]]) if hit.size else math.inf

    rng = np.random.default_rng(m)
    t = rng.integers(1, 6, (400, m)).astype(float) * 1000  # few distinct times: ties
    e = rng.random((400, m)) < 0.6
    ref = [scipy_median(t[i], e[i]) for i in range(len(t))]
    assert stats._km_points(t, e).tolist() == ref
