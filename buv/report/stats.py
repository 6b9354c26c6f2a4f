"""Statistics over the runs of a sweep: what one run scores, and what a group of runs scores.

A run's score on a metric is the mean of its last ``k`` evaluations (``final_score``), not its
last point: one evaluation of 16 validation episodes is noisy, and the last point of a curve is
the most noisy estimate of where it ended. Over the runs (seeds) of one configuration we give the
mean and the interquartile mean (IQM: the mean of the middle 50%, robust to one outlier seed),
each with a 95% stratified bootstrap confidence interval (percentile: at 5 seeds narrower than
its nominal 95%, and the report says so), the probability of improvement of one
configuration over another (``P(X > Y)`` for a run of each, ties counting half) and performance
profiles (the fraction of runs scoring above each tau) -- all as ``rliable`` computes them
(Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical Precipice", NeurIPS
2021; its resampling vectorized in ``buv.report.bootstrap``), seeded from ``buv.seeding`` (the
report is deterministic).

Frames to a threshold is a time-to-event with censoring: a run that never reached the threshold
was followed until its last evaluation and is right-censored there, never dropped and never given
a made-up time. Its summary is the Kaplan-Meier median (``scipy.stats.ecdf`` on
``scipy.stats.CensoredData``; the first time at which the estimated fraction of runs still below
the threshold drops to 0.5 or less) with the 95% interval of the Kaplan-Meier curve (Greenwood,
log-log) read at 0.5 ("-" where the band does not cross it: not estimable from these runs);
"not reached" when fewer than half the runs reach it.

The tests behind a verdict, all exact at 5 against 5 seeds: the difference of two groups' mean
scores with a two-sided permutation p-value and the permutation interval of the shift (the shifts
of one group that the same test does not reject at 5%: exact coverage under a location-shift
model, where a percentile bootstrap over 5 seeds is too narrow) -- exact over every relabelling of
the pooled runs when there are at most ``EXACT_SPLITS`` of them (252 for 5 against 5 seeds), else
``reps`` seeded random ones; for censored times to a threshold, the permutation log-rank test (the
log-rank statistic, which uses a censored run as followed-that-far rather than as a failure,
referred to its distribution over the same relabellings instead of the large-sample chi-square).
With 5 runs a side no relabelling test can go below 2/252 = 0.0079, so a family of more than 6 such
tests cannot reach 0.05 after correction. ``signflip`` tests one group of paired differences
(a policy's seeds against a deterministic PID; never below 2/32 at 5 seeds). ``holm`` adjusts a family of p-values (Holm's step-down:
the family-wise error rate held, no independence assumed). Every resampling draws from a stream
of ``buv.seeding`` named after it: the same data give the same numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from buv.report.bootstrap import interval_estimates
from buv.seeding import RunSeeds

__all__ = ["ALPHA", "Difference", "Estimate", "Median", "aggregate", "difference", "final_score",
           "holm", "km_median", "logrank_p", "performance_profile", "permutation_p",
           "pointwise_band", "probability_of_improvement", "shift_interval", "signflip",
           "speedup", "time_to_threshold"]

EXACT_SPLITS = 20_000  # permutation test: enumerate every split up to this many, else sample
ALPHA = 0.05  # the level of every interval (1 - ALPHA) and of every verdict (adjusted p <= ALPHA)


@dataclass
class Estimate:
    """A point estimate with its 95% CI over ``n`` runs (NaN when it cannot be computed)."""

    value: float
    low: float
    high: float
    n: int

    def fmt(self, spec: str = "{:.2f}") -> str:
        if self.n == 0 or not math.isfinite(self.value):
            return "-"
        v = spec.format(self.value)
        if self.n < 2 or math.isnan(self.low) or math.isnan(self.high):
            return f"{v} (n={self.n})"
        hi = "inf" if math.isinf(self.high) else spec.format(self.high)
        return f"{v} [{spec.format(self.low)}, {hi}]"


NAN_ESTIMATE = Estimate(math.nan, math.nan, math.nan, 0)


# --- one run ----------------------------------------------------------------------------------------
def final_score(values: np.ndarray, last_k: int) -> float:
    """The mean of the finite values among the last ``last_k`` evaluations (NaN if none: a control
    steps column is NaN where no validation episode reached, and such a run is censored)."""
    tail = np.asarray(values, dtype=float)[-last_k:]
    tail = tail[np.isfinite(tail)]
    return float(tail.mean()) if tail.size else math.nan


def time_to_threshold(frames: np.ndarray, values: np.ndarray, threshold: float
                      ) -> tuple[float, bool]:
    """(time, observed): the first evaluation time with ``values >= threshold`` (observed), else
    the last evaluation time (censored: the run was followed that far without reaching it)."""
    hit = np.flatnonzero(np.nan_to_num(values, nan=-np.inf) >= threshold)
    if hit.size:
        return float(frames[hit[0]]), True
    return (float(frames[-1]) if len(frames) else math.nan), False


def iqm(scores: np.ndarray) -> float:
    """The interquartile mean: the mean of the scores left after cutting ``int(0.25 n)`` from each
    end of the sorted scores -- rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(scores, 0.25,
    axis=None)``) without scipy's per-call overhead, which made the bootstrap 50x slower."""
    return float(_iqm_rows(np.asarray(scores, float).reshape(1, -1))[0])


def _iqm_rows(x: np.ndarray) -> np.ndarray:
    """``iqm`` of each row of ``x`` [R, n] at once (the bootstrap's resamples)."""
    ranked = np.sort(x, axis=1)
    cut = int(0.25 * ranked.shape[1])
    return ranked[:, cut:ranked.shape[1] - cut].mean(axis=1)


# --- a group of runs ----------------------------------------------------------------------------------
def aggregate(scores: Mapping[str, Sequence[float]], reps: int = 5000, seed: int = 0
              ) -> dict[str, dict[str, Estimate]]:
    """Per group: ``{"mean": Estimate, "iqm": Estimate}`` over its runs' finite scores, with 95%
    stratified bootstrap CIs (rliable's, ``buv.report.bootstrap``)."""
    finite = {g: np.asarray([v for v in s if v is not None and math.isfinite(v)], float)[:, None]
              for g, s in scores.items()}
    usable = {g: s for g, s in finite.items() if s.shape[0]}
    out = {g: {"mean": NAN_ESTIMATE, "iqm": NAN_ESTIMATE} for g in scores}
    if not usable:
        return out

    def mean_and_iqm(x):  # [reps, runs, 1]: rliable's aggregate_mean and our iqm per resample
        return np.stack([x.mean(axis=1).mean(axis=-1), _iqm_rows(x.reshape(x.shape[0], -1))],
                        axis=-1)

    points, cis = interval_estimates(usable, mean_and_iqm, reps, seed, "report.aggregate")
    for g, s in usable.items():
        n = s.shape[0]
        lo, hi = (cis[g][0], cis[g][1]) if n > 1 else (np.full(2, np.nan), np.full(2, np.nan))
        out[g] = {k: Estimate(float(points[g][i]), float(lo[i]), float(hi[i]), n)
                  for i, k in enumerate(("mean", "iqm"))}
    return out


def probability_of_improvement(x: Sequence[float], y: Sequence[float], reps: int = 5000,
                               seed: int = 0) -> Estimate:
    """``P(X > Y) + P(X = Y) / 2`` for a run X of one group and a run Y of the other (the
    Mann-Whitney U statistic over ``n_x * n_y``, rliable's ``probability_of_improvement``), with a
    95% bootstrap CI (rliable's, ``buv.report.bootstrap``)."""
    a = np.asarray([v for v in x if math.isfinite(v)], float)[:, None]
    b = np.asarray([v for v in y if math.isfinite(v)], float)[:, None]
    if not (a.shape[0] and b.shape[0]):
        return NAN_ESTIMATE
    points, cis = interval_estimates({"pair": (a, b)}, _improvement, reps, seed,
                                     "report.improvement")
    n = min(a.shape[0], b.shape[0])
    ci = np.asarray(cis["pair"], float).ravel()
    lo, hi = (float(ci[0]), float(ci[1])) if n > 1 else (math.nan, math.nan)
    return Estimate(float(np.asarray(points["pair"]).ravel()[0]), lo, hi, n)


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """[reps, n_x, tasks], [reps, n_y, tasks] -> [reps, 1]: the mean over tasks of
    ``(#(x > y) + #(x = y) / 2) / (n_x n_y)``, which is scipy's Mann-Whitney U over ``n_x n_y``
    (rliable; the same floats: counts of halves are exact) and 0.5 for equal samples."""
    gt = (x[:, :, None] > y[:, None]).sum(axis=(1, 2))
    eq = (x[:, :, None] == y[:, None]).sum(axis=(1, 2))
    return ((gt + 0.5 * eq) / (x.shape[1] * y.shape[1])).mean(axis=-1, keepdims=True)


def performance_profile(scores: Mapping[str, Sequence[float]], taus: np.ndarray, reps: int = 2000,
                        seed: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per group: (fraction of runs with a score > tau for each of ``taus``, its 95% CI low, high):
    rliable's ``create_performance_profile`` (score distributions, percentile CIs)."""
    finite = {g: np.asarray([v for v in s if math.isfinite(v)], float)[:, None]
              for g, s in scores.items()}
    finite = {g: s for g, s in finite.items() if s.shape[0]}
    if not finite:
        return {}
    taus = np.asarray(taus, float)

    def above(x):  # [reps, runs, tasks] -> [reps, taus]
        return (x.reshape(x.shape[0], -1)[:, :, None] > taus).mean(axis=1)

    prof, cis = interval_estimates(finite, above, reps, seed, "report.profile")
    return {g: (np.asarray(prof[g]), np.asarray(cis[g][0]), np.asarray(cis[g][1])) for g in finite}


def pointwise_band(ys: np.ndarray, reps: int = 2000, seed: int = 0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ys [runs, points] -> the mean over runs at each point (NaNs left out) and its 95% bootstrap
    band (runs resampled at each point, rliable's bootstrap); a NaN band for fewer than 2 runs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(ys, axis=0)
    if ys.shape[0] < 2:
        nan = np.full(mean.shape, np.nan)
        return mean, nan, nan

    def mean_over_runs(x):  # [reps, runs, points] -> [reps, points]
        return np.nanmean(x, axis=1)

    _, cis = interval_estimates({"curve": ys}, mean_over_runs, reps, seed, "report.band")
    return mean, np.asarray(cis["curve"][0]), np.asarray(cis["curve"][1])


# --- censored times -----------------------------------------------------------------------------------
@dataclass
class Median:
    """Kaplan-Meier median of a censored time (``value`` NaN: not reached by half the runs)."""

    value: float
    low: float
    high: float
    observed: int  # runs that reached the threshold
    n: int  # runs
    followed: float  # the longest time any run was followed (for "> followed")

    def fmt(self, spec: str = "{:.0f}") -> str:
        if self.n == 0:
            return "-"
        if not math.isfinite(self.value):
            return f"not reached (> {spec.format(self.followed)})"
        hi = spec.format(self.high) if math.isfinite(self.high) else "-"
        lo = spec.format(self.low) if math.isfinite(self.low) else "-"
        return f"{spec.format(self.value)} [{lo}, {hi}]"


def _first_at_or_below(times: np.ndarray, probs: np.ndarray, level: float = 0.5) -> float:
    idx = np.flatnonzero(probs <= level + 1e-12)
    return float(times[idx[0]]) if idx.size else math.nan


def _km(t: np.ndarray, e: np.ndarray):
    from scipy.stats import CensoredData, ecdf

    return ecdf(CensoredData(uncensored=t[e], right=t[~e])).sf


def _km_points(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The KM median of each row of times ``t`` [R, m] (``e``: observed), inf when not reached:
    ``scipy.stats.ecdf``'s product ``prod (n - d) / n`` over the sorted unique times, in its order
    (the same floats), for all the bootstrap's resamples at once."""
    order = np.argsort(t, axis=1, kind="stable")
    ts, es = np.take_along_axis(t, order, axis=1), np.take_along_axis(e, order, axis=1)
    m = ts.shape[1]
    first = np.ones(ts.shape, bool)
    first[:, 1:] = ts[:, 1:] > ts[:, :-1]  # the first instance of each unique time
    at_risk = np.arange(m, 0, -1)
    deaths = ((ts[:, :, None] == ts[:, None, :]) & es[:, None, :]).sum(axis=2)
    sf = np.cumprod(np.where(first, (at_risk - deaths) / at_risk, 1.0), axis=1)
    hit = first & (sf <= 0.5 + 1e-12)
    return np.where(hit.any(axis=1), ts[np.arange(ts.shape[0]), hit.argmax(axis=1)], math.inf)


def km_median(times: Sequence[float], observed: Sequence[bool]) -> Median:
    """The Kaplan-Meier median of ``times`` (``observed`` False: right-censored at that time)."""
    t = np.asarray(times, float)
    e = np.asarray(observed, bool)
    keep = np.isfinite(t)
    t, e = t[keep], e[keep]
    n, k = int(t.size), int(e.sum())
    followed = float(t.max()) if n else math.nan
    if k == 0:
        return Median(math.nan, math.nan, math.nan, 0, n, followed)
    sf = _km(t, e)
    value = _first_at_or_below(sf.quantiles, sf.probabilities)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ci = sf.confidence_interval(0.95, method="log-log")
    low = _first_at_or_below(sf.quantiles, np.nan_to_num(ci.low.probabilities, nan=0.0))
    high = _first_at_or_below(sf.quantiles, np.nan_to_num(ci.high.probabilities, nan=1.0))
    return Median(value, low, high, k, n, followed)


def speedup(without: tuple[Sequence[float], Sequence[bool]], with_: tuple[Sequence[float], Sequence[bool]],
            reps: int = 2000, seed: int = 0) -> Estimate:
    """KM median time without / with (> 1: "with" reaches the threshold sooner), with a 95%
    bootstrap CI (runs resampled within each arm; a resample whose median is not reached counts
    as an infinite time, so the CI can be one-sided: ``high`` inf). NaN when either median is not
    reached."""
    a_t, a_e = np.asarray(without[0], float), np.asarray(without[1], bool)
    b_t, b_e = np.asarray(with_[0], float), np.asarray(with_[1], bool)
    ma, mb = km_median(a_t, a_e).value, km_median(b_t, b_e).value
    n = min(a_t.size, b_t.size)
    if not (math.isfinite(ma) and math.isfinite(mb)) or mb == 0:
        return Estimate(math.nan, math.nan, math.nan, n)
    rng = RunSeeds(seed).numpy_generator("report.speedup")
    draws = [(rng.integers(0, a_t.size, a_t.size), rng.integers(0, b_t.size, b_t.size))
             for _ in range(reps)]
    ia, ib = (np.stack(d) for d in zip(*draws, strict=True))
    ra, rb = _km_points(a_t[ia], a_e[ia]), _km_points(b_t[ib], b_e[ib])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(np.isinf(ra) & np.isinf(rb), math.nan, np.where(
            np.isinf(ra), math.inf, np.where(np.isinf(rb), 0.0, ra / rb)))
    ratios = ratios[~np.isnan(ratios)]
    if n < 2 or not ratios.size:
        return Estimate(ma / mb, math.nan, math.nan, n)
    lo, hi = np.quantile(ratios, [0.025, 0.975], method="inverted_cdf")
    return Estimate(ma / mb, float(lo), float(hi), n)


# --- tests behind a verdict ------------------------------------------------------------------------
def _finite(x: Sequence[float]) -> np.ndarray:
    a = np.asarray([v for v in x if v is not None], float)
    return a[np.isfinite(a)]


def _relabellings(n: int, k: int, reps: int, seed: int, name: str) -> np.ndarray:
    """Which of ``n`` pooled runs go to the first group (bool [S, n]), row 0 the observed split
    (the first ``k`` runs): every split when there are at most ``EXACT_SPLITS`` (itertools'
    order, which starts with the observed one), else the observed split and ``reps`` random ones
    from the seeded stream ``name`` (so that p > 0)."""
    import itertools

    if math.comb(n, k) <= EXACT_SPLITS:
        idx = np.array(list(itertools.combinations(range(n), k))).reshape(-1, k)
    else:
        rng = RunSeeds(seed).numpy_generator(name)
        idx = np.argsort(rng.random((reps, n)), axis=1)[:, :k]
        idx = np.concatenate([np.arange(k)[None], idx])
    member = np.zeros((idx.shape[0], n), bool)
    np.put_along_axis(member, idx, True, axis=1)
    return member


def _tolerance(values: np.ndarray) -> float:
    """How much smaller than the observed statistic a relabelled one may be and still count as
    "as extreme" (float sums of the same numbers in another order differ in the last bits)."""
    return 1e-12 * max(1.0, float(np.abs(values).max())) if values.size else 1e-12


def permutation_p(x: Sequence[float], y: Sequence[float], reps: int = 20_000, seed: int = 0) -> float:
    """Two-sided permutation p-value of ``mean(x) - mean(y)`` (NaN values dropped): the fraction of
    relabellings of the pooled runs whose |difference| is at least the observed one (exact, or
    ``reps`` seeded ones with the observed split counted: ``_relabellings``). NaN when either
    group is empty."""
    a, b = _finite(x), _finite(y)
    if not (a.size and b.size):
        return math.nan
    shift = _shift_statistics(a, b, reps, seed)
    return shift.p(0.0)


@dataclass
class _ShiftStatistics:
    """The permutation distribution of the mean difference after shifting the first group by
    ``delta``: relabelling s gives ``A[s] - delta * B[s]`` (the observed one ``d - delta``)."""

    A: np.ndarray
    B: np.ndarray
    d: float
    tol: float

    def p(self, delta: float) -> float:
        observed = abs(self.d - delta) - self.tol
        return float((np.abs(self.A - delta * self.B) >= observed).mean())


def _shift_statistics(a: np.ndarray, b: np.ndarray, reps: int, seed: int) -> _ShiftStatistics:
    pooled = np.concatenate([a, b])
    member = _relabellings(pooled.size, a.size, reps, seed, "report.permutation")
    total = pooled.sum()
    sa = member @ pooled
    k = member[:, :a.size].sum(axis=1)  # how many of the first group's runs stay in it
    A = sa / a.size - (total - sa) / b.size
    B = k / a.size - (a.size - k) / b.size  # d/d(delta) of minus the relabelled difference
    return _ShiftStatistics(A, B, float(a.mean() - b.mean()), _tolerance(pooled))


def shift_interval(x: Sequence[float], y: Sequence[float], alpha: float = ALPHA,
                   reps: int = 20_000, seed: int = 0) -> tuple[float, float]:
    """The (1 - alpha) permutation interval of the shift ``mean(x) - mean(y)``: every delta for
    which the permutation test of ``x - delta`` against ``y`` gives p > alpha (the connected
    range around the observed difference, by bisection). Its coverage is exact under a shift
    model, at any n; it is infinite when no relabelling can reach p <= alpha (e.g. 2 against 2
    runs), and NaN with fewer than 2 runs a side."""
    a, b = _finite(x), _finite(y)
    if a.size < 2 or b.size < 2:
        return math.nan, math.nan
    st = _shift_statistics(a, b, reps, seed)
    if float((np.abs(st.B) >= 1 - 1e-12).mean()) > alpha:  # the p-value's floor far from d
        return -math.inf, math.inf
    scale = max(float(np.ptp(np.concatenate([a, b]))), abs(st.d), 1e-12)
    near = max(1e-9 * scale, 10 * st.tol)  # within float noise of the estimate: a point
    return tuple(_invert(st.p, st.d, direction, scale, alpha, near) for direction in (-1.0, 1.0))


def holm(ps: Sequence[float]) -> list[float]:
    """Holm-adjusted p-values of one family, in the given order: the i-th smallest of the m finite
    p-values times (m - i + 1), made non-decreasing, capped at 1 (NaN stays NaN and is not counted
    in m). Reject where the adjusted p <= alpha: the family-wise error rate is then <= alpha."""
    p = np.asarray([math.nan if v is None else v for v in ps], float)
    out = np.full(p.shape, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    steps = (m - np.arange(m)) * p[order]
    out[order] = np.minimum(np.maximum.accumulate(steps), 1.0)
    return [float(v) for v in out]


def clopper_pearson(k: int, n: int, alpha: float = ALPHA) -> tuple[float, float]:
    """The exact (Clopper-Pearson) ``1 - alpha`` interval of a proportion ``k / n``: its
    coverage is at least nominal at every n, where a normal-approximation interval is not at a
    handful of runs."""
    from scipy.stats import beta

    if not 0 <= k <= n or n < 1:
        raise ValueError(f"k={k}, n={n}: need 0 <= k <= n and n >= 1")
    lo = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


def fisher_p(k_x: int, n_x: int, k_y: int, n_y: int) -> float:
    """Fisher's exact two-sided p that two proportions ``k_x / n_x`` and ``k_y / n_y`` are one."""
    from scipy.stats import fisher_exact

    return float(fisher_exact([[k_x, n_x - k_x], [k_y, n_y - k_y]]).pvalue)


@dataclass
class Difference:
    """``mean(x) - mean(y)`` with its 95% permutation interval and the permutation p-value."""

    value: float
    low: float
    high: float
    p: float
    n_x: int
    n_y: int

    def fmt(self, spec: str = "{:+.2f}") -> str:
        if not math.isfinite(self.value):
            return "-"
        if math.isnan(self.low) or math.isnan(self.high):
            return spec.format(self.value)
        lo = "-inf" if math.isinf(self.low) else spec.format(self.low)
        hi = "inf" if math.isinf(self.high) else spec.format(self.high)
        return f"{spec.format(self.value)} [{lo}, {hi}]"

    def fmt_p(self) -> str:
        return fmt_p(self.p)


def fmt_p(p: float) -> str:
    """A p-value as the tables print it ('-' when there is none, '< 0.001' below 0.0005)."""
    if p is None or not math.isfinite(p):
        return "-"
    return f"{p:.3f}" if p >= 0.0005 else "< 0.001"


def difference(x: Sequence[float], y: Sequence[float], reps: int = 20_000, seed: int = 0
               ) -> Difference:
    """The difference of means of two groups of runs (NaN scores dropped: censored runs are
    reported beside it, not averaged), its 95% permutation interval (``shift_interval``) and the
    two-sided permutation p-value (``permutation_p``), from the same relabellings."""
    a, b = _finite(x), _finite(y)
    if not (a.size and b.size):
        return Difference(math.nan, math.nan, math.nan, math.nan, a.size, b.size)
    lo, hi = shift_interval(a, b, ALPHA, reps, seed)
    return Difference(float(a.mean() - b.mean()), lo, hi, permutation_p(a, b, reps, seed),
                      a.size, b.size)


def logrank_p(x: tuple[Sequence[float], Sequence[bool]], y: tuple[Sequence[float], Sequence[bool]],
              reps: int = 20_000, seed: int = 0) -> float:
    """Two-sided permutation log-rank p-value comparing two groups' censored times (``(times,
    observed)``; observed False: right-censored at that time): the fraction of relabellings of
    the pooled (time, observed) pairs whose log-rank chi-square ``(O - E)^2 / V`` is at least the
    observed one (exact, or seeded: ``_relabellings``). NaN when no run of either group reached."""
    t = np.concatenate([np.asarray(x[0], float), np.asarray(y[0], float)])
    e = np.concatenate([np.asarray(x[1], bool), np.asarray(y[1], bool)])
    in_x = np.arange(t.size) < len(x[0])
    keep = np.isfinite(t)
    t, e, in_x = t[keep], e[keep], in_x[keep]
    if not e.any() or not in_x.any() or in_x.all():
        return math.nan
    times = np.unique(t[e])
    at_risk = (t[:, None] >= times[None]).astype(float)  # [runs, event times]
    events = ((t[:, None] == times[None]) & e[:, None]).astype(float)
    n, d = at_risk.sum(0), events.sum(0)
    member = _relabellings(t.size, int(in_x.sum()), reps, seed, "report.logrank").astype(float)
    share = (member @ at_risk) / n  # the first group's share of those at risk at each event time
    o_minus_e = (member @ events - d * share).sum(1)
    v = (d * share * (1 - share) * (n - d) / np.maximum(n - 1, 1)).sum(1)
    chi2 = np.where(v > 0, o_minus_e**2 / np.where(v > 0, v, 1.0), 0.0)
    return float((chi2 >= chi2[0] - _tolerance(chi2)).mean())  # row 0: the observed split


def signflip(d: Sequence[float], reps: int = 20_000, seed: int = 0) -> Difference:
    """One group of paired differences (e.g. each seed's policy minus a deterministic PID on the
    same starts): their mean, the two-sided sign-flip p-value (the fraction of the 2^n sign
    assignments whose |mean| is at least the observed one: exact up to 2^14, else ``reps`` seeded
    ones with the observed counted) and its 95% interval by inversion (the deltas that the test
    of ``d - delta`` keeps; exact coverage for differences symmetric about delta). At 5 seeds
    the p-value cannot go below 2/32 = 0.0625."""
    a = _finite(d)
    if not a.size:
        return Difference(math.nan, math.nan, math.nan, math.nan, 0, 0)
    n = a.size
    if n <= 14:
        signs = 1.0 - 2.0 * ((np.arange(2**n)[:, None] >> np.arange(n)[None]) & 1)
    else:
        rng = RunSeeds(seed).numpy_generator("report.signflip")
        signs = np.concatenate([np.ones((1, n)), rng.choice([-1.0, 1.0], size=(reps, n))])
    tol = _tolerance(a)

    def p(delta: float) -> float:
        x = a - delta
        return float((np.abs(signs @ x) / n >= abs(x.mean()) - tol).mean())

    est = float(a.mean())
    lo = hi = math.nan
    if n > 1:
        floor = 2 / signs.shape[0] if n <= 14 else 1 / signs.shape[0]
        if floor > ALPHA:
            lo, hi = -math.inf, math.inf
        else:
            scale = max(float(np.ptp(a)), abs(est), 1e-12)
            near = max(1e-9 * scale, 10 * tol)
            lo, hi = (_invert(p, est, direction, scale, ALPHA, near) for direction in (-1.0, 1.0))
    return Difference(est, lo, hi, p(0.0), n, 0)


def _invert(p: Callable[[float], float], est: float, direction: float, scale: float,
            alpha: float, near: float) -> float:
    """The edge, on one side of ``est``, of the deltas with ``p(delta) > alpha``: doubling steps
    out from ``est`` until rejected, then bisection to float precision; ``est`` itself when the
    edge is within ``near`` of it (no spread), infinite when nothing is rejected."""
    inside, step = est, scale
    while p(est + direction * step) > alpha:
        step *= 2
        if step > 1e12 * scale:  # the callers check that the p-value's floor is <= alpha
            return direction * math.inf
    outside = est + direction * step
    for _ in range(200):
        mid = 0.5 * (inside + outside)
        if mid in (inside, outside):
            break
        inside, outside = (mid, outside) if p(mid) > alpha else (inside, mid)
    return est if abs(inside - est) <= near else inside
