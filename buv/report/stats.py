"""Statistics over the runs of a sweep: what one run scores, and what a group of runs scores.

A run's score on a metric is the mean of its last ``k`` evaluations (``final_score``), not its
last point: one evaluation of 16 validation episodes is noisy, and the last point of a curve is
the most noisy estimate of where it ended. Over the runs (seeds) of one configuration we give the
mean and the interquartile mean (IQM: the mean of the middle 50%, robust to one outlier seed),
each with a 95% stratified bootstrap confidence interval, the probability of improvement of one
configuration over another (``P(X > Y)`` for a run of each, ties counting half) and performance
profiles (the fraction of runs scoring above each tau) -- all with ``rliable`` (Agarwal et al.,
"Deep Reinforcement Learning at the Edge of the Statistical Precipice", NeurIPS 2021), seeded from
``buv.seeding`` (the report is deterministic).

Frames to a threshold is a time-to-event with censoring: a run that never reached the threshold
was followed until its last evaluation and is right-censored there, never dropped and never given
a made-up time. Its summary is the Kaplan-Meier median (``scipy.stats.ecdf`` on
``scipy.stats.CensoredData``; the first time at which the estimated fraction of runs still below
the threshold drops to 0.5 or less) with the 95% interval of the Kaplan-Meier curve (Greenwood,
log-log) read at 0.5 ("-" where the band does not cross it: not estimable from these runs);
"not reached" when fewer than half the runs reach it.

The tests behind a verdict: the difference of two groups' mean scores with a 95% bootstrap CI
(runs resampled within each group) and a two-sided permutation p-value (exact over every split of
the pooled runs when there are at most ``EXACT_SPLITS`` of them -- 252 for 5 against 5 seeds --
else a seeded Monte Carlo); for censored times to a threshold, the log-rank test
(``scipy.stats.logrank``), which uses the censored runs as followed-that-far, not as failures.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from buv.seeding import RunSeeds

__all__ = ["Difference", "Estimate", "Median", "aggregate", "difference", "final_score",
           "km_median", "logrank_p", "performance_profile", "permutation_p", "pointwise_band",
           "probability_of_improvement", "speedup", "time_to_threshold"]

EXACT_SPLITS = 20_000  # permutation test: enumerate every split up to this many, else sample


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


@contextmanager
def _seeded_numpy_global(seed: int, name: str):
    """rliable 1.2's ``StratifiedBootstrap`` draws its indices from numpy's global RNG (it hands
    ``random_state`` to arch but calls ``np.random.choice`` itself): seed the global RNG from the
    named stream for the call, then put its state back."""
    saved = np.random.get_state()
    np.random.seed(RunSeeds(seed).seed(name) % 2**32)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # constant data, all-NaN resamples
            yield
    finally:
        np.random.set_state(saved)


def _interval_estimates(scores: Mapping, fn: Callable, reps: int, seed: int, name: str):
    from rliable import library as rly

    with _seeded_numpy_global(seed, name):
        return rly.get_interval_estimates(dict(scores), fn, reps=reps)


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
    x = np.sort(np.asarray(scores, float).ravel())
    cut = int(0.25 * x.size)
    return float(x[cut:x.size - cut].mean())


# --- a group of runs ----------------------------------------------------------------------------------
def aggregate(scores: Mapping[str, Sequence[float]], reps: int = 5000, seed: int = 0
              ) -> dict[str, dict[str, Estimate]]:
    """Per group: ``{"mean": Estimate, "iqm": Estimate}`` over its runs' finite scores, with 95%
    stratified bootstrap CIs (rliable)."""
    from rliable import metrics

    finite = {g: np.asarray([v for v in s if v is not None and math.isfinite(v)], float)[:, None]
              for g, s in scores.items()}
    usable = {g: s for g, s in finite.items() if s.shape[0]}
    out = {g: {"mean": NAN_ESTIMATE, "iqm": NAN_ESTIMATE} for g in scores}
    if not usable:
        return out

    def fn(x):
        return np.array([metrics.aggregate_mean(x), iqm(x)])

    points, cis = _interval_estimates(usable, fn, reps, seed, "report.aggregate")
    for g, s in usable.items():
        n = s.shape[0]
        lo, hi = (cis[g][0], cis[g][1]) if n > 1 else (np.full(2, np.nan), np.full(2, np.nan))
        out[g] = {k: Estimate(float(points[g][i]), float(lo[i]), float(hi[i]), n)
                  for i, k in enumerate(("mean", "iqm"))}
    return out


def probability_of_improvement(x: Sequence[float], y: Sequence[float], reps: int = 5000,
                               seed: int = 0) -> Estimate:
    """``P(X > Y) + P(X = Y) / 2`` for a run X of one group and a run Y of the other (the
    Mann-Whitney U statistic over ``n_x * n_y``), with a 95% bootstrap CI (rliable)."""
    from rliable import metrics

    a = np.asarray([v for v in x if math.isfinite(v)], float)[:, None]
    b = np.asarray([v for v in y if math.isfinite(v)], float)[:, None]
    if not (a.shape[0] and b.shape[0]):
        return NAN_ESTIMATE
    points, cis = _interval_estimates({"pair": (a, b)}, metrics.probability_of_improvement, reps,
                                      seed, "report.improvement")
    n = min(a.shape[0], b.shape[0])
    ci = np.asarray(cis["pair"], float).ravel()
    lo, hi = (float(ci[0]), float(ci[1])) if n > 1 else (math.nan, math.nan)
    return Estimate(float(np.asarray(points["pair"]).ravel()[0]), lo, hi, n)


def performance_profile(scores: Mapping[str, Sequence[float]], taus: np.ndarray, reps: int = 2000,
                        seed: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per group: (fraction of runs with a score > tau for each of ``taus``, its 95% CI low, high)."""
    from rliable import library as rly

    finite = {g: np.asarray([v for v in s if math.isfinite(v)], float)[:, None]
              for g, s in scores.items()}
    finite = {g: s for g, s in finite.items() if s.shape[0]}
    if not finite:
        return {}
    with _seeded_numpy_global(seed, "report.profile"):
        prof, cis = rly.create_performance_profile(finite, taus, reps=reps)
    return {g: (np.asarray(prof[g]), np.asarray(cis[g][0]), np.asarray(cis[g][1])) for g in finite}


def pointwise_band(ys: np.ndarray, reps: int = 2000, seed: int = 0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ys [runs, points] -> the mean over runs at each point (NaNs left out) and its 95% bootstrap
    band (runs resampled at each point, rliable); a NaN band for fewer than 2 runs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(ys, axis=0)
    if ys.shape[0] < 2:
        nan = np.full(mean.shape, np.nan)
        return mean, nan, nan

    def fn(x):
        return np.nanmean(x, axis=0)

    _, cis = _interval_estimates({"curve": ys}, fn, reps, seed, "report.band")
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


def _km_point(t: np.ndarray, e: np.ndarray) -> float:
    """The KM median alone (inf when not reached), for the bootstrap."""
    if not e.any():
        return math.inf
    sf = _km(t, e)
    v = _first_at_or_below(sf.quantiles, sf.probabilities)
    return v if math.isfinite(v) else math.inf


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
    ratios = np.empty(reps)
    for i in range(reps):
        ia, ib = rng.integers(0, a_t.size, a_t.size), rng.integers(0, b_t.size, b_t.size)
        ra, rb = _km_point(a_t[ia], a_e[ia]), _km_point(b_t[ib], b_e[ib])
        ratios[i] = math.nan if math.isinf(ra) and math.isinf(rb) else (
            math.inf if math.isinf(ra) else 0.0 if math.isinf(rb) else ra / rb)
    ratios = ratios[~np.isnan(ratios)]
    if n < 2 or not ratios.size:
        return Estimate(ma / mb, math.nan, math.nan, n)
    lo, hi = np.quantile(ratios, [0.025, 0.975], method="inverted_cdf")
    return Estimate(ma / mb, float(lo), float(hi), n)


# --- tests behind a verdict ------------------------------------------------------------------------
def _finite(x: Sequence[float]) -> np.ndarray:
    a = np.asarray([v for v in x if v is not None], float)
    return a[np.isfinite(a)]


def permutation_p(x: Sequence[float], y: Sequence[float], reps: int = 20_000, seed: int = 0) -> float:
    """Two-sided permutation p-value of ``mean(x) - mean(y)`` (NaN values dropped): the fraction of
    relabellings of the pooled runs whose |difference| is at least the observed one. Exact (every
    split) when there are at most ``EXACT_SPLITS`` splits, else ``reps`` seeded random ones (with the
    observed split counted, so p > 0). NaN when either group is empty."""
    import itertools

    a, b = _finite(x), _finite(y)
    if not (a.size and b.size):
        return math.nan
    pooled, n = np.concatenate([a, b]), a.size
    observed = abs(a.mean() - b.mean()) - 1e-12 * max(1.0, float(np.abs(pooled).max()))
    total = pooled.sum()
    if math.comb(pooled.size, n) <= EXACT_SPLITS:
        idx = np.array(list(itertools.combinations(range(pooled.size), n)))
        sa = pooled[idx].sum(axis=1)
        diffs = np.abs(sa / n - (total - sa) / b.size)
        return float((diffs >= observed).mean())
    rng = RunSeeds(seed).numpy_generator("report.permutation")
    hits = 1
    for _ in range(reps):
        perm = rng.permutation(pooled)
        hits += abs(perm[:n].mean() - perm[n:].mean()) >= observed
    return hits / (reps + 1)


@dataclass
class Difference:
    """``mean(x) - mean(y)`` with its 95% bootstrap CI and the permutation p-value."""

    value: float
    low: float
    high: float
    p: float
    n_x: int
    n_y: int

    def fmt(self, spec: str = "{:+.2f}") -> str:
        if not math.isfinite(self.value):
            return "-"
        ci = (f" [{spec.format(self.low)}, {spec.format(self.high)}]"
              if math.isfinite(self.low) and math.isfinite(self.high) else "")
        return f"{spec.format(self.value)}{ci}"

    def fmt_p(self) -> str:
        return "-" if not math.isfinite(self.p) else f"{self.p:.3f}"


def difference(x: Sequence[float], y: Sequence[float], reps: int = 5000, seed: int = 0) -> Difference:
    """The difference of means of two groups of runs (NaN scores dropped: censored runs are
    reported beside it, not averaged), a 95% percentile-bootstrap CI (each group resampled with
    replacement, seeded) and the two-sided permutation p-value (``permutation_p``)."""
    a, b = _finite(x), _finite(y)
    if not (a.size and b.size):
        return Difference(math.nan, math.nan, math.nan, math.nan, a.size, b.size)
    value = float(a.mean() - b.mean())
    lo = hi = math.nan
    if a.size > 1 and b.size > 1:
        rng = RunSeeds(seed).numpy_generator("report.difference")
        boots = (a[rng.integers(0, a.size, (reps, a.size))].mean(axis=1)
                 - b[rng.integers(0, b.size, (reps, b.size))].mean(axis=1))
        lo, hi = (float(q) for q in np.quantile(boots, [0.025, 0.975]))
    return Difference(value, lo, hi, permutation_p(a, b, seed=seed), a.size, b.size)


def logrank_p(x: tuple[Sequence[float], Sequence[bool]], y: tuple[Sequence[float], Sequence[bool]]
              ) -> float:
    """Two-sided log-rank p-value comparing two groups' censored times (``(times, observed)``;
    observed False: right-censored at that time). NaN when no run of either group reached."""
    from scipy.stats import CensoredData, logrank

    def data(t, e):
        t, e = np.asarray(t, float), np.asarray(e, bool)
        keep = np.isfinite(t)
        return CensoredData(uncensored=t[keep & e], right=t[keep & ~e])

    if not (np.any(x[1]) or np.any(y[1])):
        return math.nan
    return float(logrank(data(*x), data(*y)).pvalue)
