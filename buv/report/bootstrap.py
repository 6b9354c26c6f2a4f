"""rliable's stratified bootstrap, with every resample drawn at once and the statistic computed on
all of them in one numpy call.

``rliable.library.get_interval_estimates`` (Agarwal et al., "Deep Reinforcement Learning at the
Edge of the Statistical Precipice", NeurIPS 2021) resamples the runs of each task with
replacement and hands each resample to the statistic in a Python loop (``arch``'s bootstrap);
a statistic such as rliable's probability of improvement then calls ``scipy.stats.mannwhitneyu``
once per resample, which made a report spend most of its time in per-call overhead. This module
draws the same indices from the same stream (rliable calls ``np.random.choice(n, shape)`` on
numpy's global RNG once per resample and per array: the same integers as one
``np.random.randint(0, n, (reps, *shape))`` when there is one array), applies a statistic that
takes a leading resample axis, and reads ``arch``'s percentile interval from the results: the same
point estimates and intervals as rliable's (``tests/test_report.py`` holds it to rliable's own).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager

import numpy as np

from buv.seeding import RunSeeds

__all__ = ["interval_estimates"]


@contextmanager
def seeded_numpy_global(seed: int, name: str):
    """Seed numpy's global RNG from the named stream of ``buv.seeding`` for the call (rliable's
    resampling reads that RNG), then put its state back."""
    saved = np.random.get_state()
    np.random.seed(RunSeeds(seed).seed(name) % 2**32)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # constant data, all-NaN resamples
            yield
    finally:
        np.random.set_state(saved)


def _resample(arrays: Sequence[np.ndarray], reps: int) -> list[np.ndarray]:
    """``reps`` stratified resamples of each array [runs, ...] -> [reps, runs, ...]: runs drawn
    with replacement independently at every other index (rliable's ``StratifiedBootstrap``, or
    its ``StratifiedIndependentBootstrap`` for several arrays, which draws them in turn per
    resample)."""
    # rliable's draws, resample after resample and array after array, are one legacy ``randint``
    # per element in that order (each a masked rejection on its own bound): one call with each
    # element's bound as an array reads the same stream, without a Python call per resample.
    sizes = [a.size for a in arrays]
    bounds = np.concatenate([np.full(s, a.shape[0]) for a, s in zip(arrays, sizes, strict=True)])
    flat = np.random.randint(0, np.broadcast_to(bounds, (reps, bounds.size)))
    ends = np.cumsum(sizes)
    draws = [flat[:, end - s:end].reshape(reps, *a.shape)
             for a, s, end in zip(arrays, sizes, ends, strict=True)]
    return [np.take_along_axis(np.broadcast_to(a, (reps, *a.shape)), idx, axis=1)
            for a, idx in zip(arrays, draws, strict=True)]


def interval_estimates(scores: Mapping[str, np.ndarray | tuple[np.ndarray, ...]],
                       statistic: Callable[..., np.ndarray], reps: int, seed: int, name: str,
                       size: float = 0.95) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """``(points, intervals)`` per key, as ``rliable.library.get_interval_estimates(scores, f,
    reps=reps)`` returns them with numpy's global RNG seeded from stream ``name``: ``points[key]``
    the statistic on the data [k], ``intervals[key]`` its percentile interval [2, k] (row 0 the
    lower bounds). ``statistic(*arrays)`` takes arrays with a leading resample axis
    [reps, runs, ...] and returns [reps, k]; a value of ``scores`` is one array or a tuple of
    arrays (resampled independently, e.g. the two groups of a probability of improvement)."""
    points, intervals = {}, {}
    alpha = (1.0 - size) / 2
    with seeded_numpy_global(seed, name):
        for key, value in scores.items():
            arrays = [np.asarray(a, float)
                      for a in (value if isinstance(value, tuple) else (value,))]
            points[key] = np.asarray(statistic(*(a[None] for a in arrays)))[0]
            results = np.asarray(statistic(*_resample(arrays, reps)), float).reshape(reps, -1)
            intervals[key] = np.stack([
                np.percentile(results[:, i], [100 * alpha, 100 * (1.0 - alpha)])
                for i in range(results.shape[1])], axis=1)
    return points, intervals
