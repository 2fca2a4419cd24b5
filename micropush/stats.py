"""The percentile bootstrap every interval of the project comes from, in numpy alone, so that a
training's validation (micropush.learn.validation), the studies (analysis.stats, which builds its
paired and stratified estimates on it) and the calibration's refits (micropush.calibration.fit)
share one definition: `percentile_interval` of the resampled estimates.
"""

from __future__ import annotations

import zlib

import numpy as np

N_BOOT = 2000


def keyed_rng(*key, seed: int = 0) -> np.random.Generator:
    """A bootstrap stream named by what it is for (`key`, any repr-able values): a cell's
    intervals do not move when other cells come, go or reorder."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(repr(key).encode())]))


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, n_boot: int = N_BOOT) -> tuple[float, float, float]:
    """Mean and 95% percentile-bootstrap interval of `values` over seeds (NaN when empty). The same
    as scipy.stats.bootstrap(method="percentile") in what it computes; hand-written so that each
    cell draws from its own keyed stream (`keyed_rng`) in a fixed order, which keeps committed
    intervals bit-stable."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return np.nan, np.nan, np.nan
    means = v[rng.integers(0, len(v), size=(n_boot, len(v)))].mean(axis=1)
    return (float(v.mean()), *percentile_interval(means))


def percentile_interval(draws, integer: bool = False) -> tuple[float, float]:
    """The 95% percentile interval of bootstrap `draws` (their 2.5th and 97.5th percentiles, NaN
    draws left out: a ratio undefined in a resample). With `integer`, the draws at or just
    outside those percentiles, so that an integer's interval is of integers."""
    d = np.asarray(draws, dtype=float)
    lo, hi = ("lower", "higher") if integer else ("linear", "linear")
    return float(np.nanpercentile(d, 2.5, method=lo)), float(np.nanpercentile(d, 97.5, method=hi))
