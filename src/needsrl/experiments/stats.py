"""Intervals for claims over seeds or episodes (scipy's t tests, not hand-rolled).

A percentile bootstrap undercovers at a handful of seeds: for two variants with the same
mean it excludes zero in ~22% of trials at 3 seeds each (nominal 5%), and its one-sample
interval can never reach past the sample's own extremes. Student's / Welch's t keeps its
level there (``tests/test_fig4.py`` checks it) and agrees with the bootstrap at the 25-100
episodes of an evaluation, so every mean's interval here is a t interval.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
from scipy import stats

RATE = (0.0, 1.0)
"""The range of a success rate or tracked fraction (``bounds`` of a rate's interval)."""
BOUNDS: dict[str, tuple[float, float]] = {
    "success_rate": RATE,
    "tracked_fraction": RATE,
    "path_distance": (0.0, float("inf")),
}
"""The range of each bounded metric the reports summarise, by its name (``BOUNDS.get``)."""


def t_interval(
    x: Sequence[float],
    y: Sequence[float] | None = None,
    bounds: tuple[float, float] | None = None,
) -> tuple:
    """``(value, low, high)``: the mean of ``x`` (or, given ``y``, the difference of the
    means) and its 95% t interval: Student's for one sample, Welch's for two independent
    ones. Samples without spread give a point interval; a difference with a sample of one
    value has no interval (NaN: Welch's needs each sample's variance). ``bounds``: the range the mean
    lies in (``RATE`` for a rate; for a difference of rates, ``(-1, 1)``), which the
    interval is cut to: a symmetric t interval of rates near 1 reaches past 1, where the
    mean cannot be."""
    value, low, high = _t_interval(x, y)
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return value, low, high


def _t_interval(x: Sequence[float], y: Sequence[float] | None) -> tuple:
    a = np.asarray(x, dtype=np.float64)
    b = None if y is None else np.asarray(y, dtype=np.float64)
    value = float(a.mean() - (0.0 if b is None else b.mean()))
    if b is not None and min(len(a), len(b)) < 2:  # Welch's needs each sample's variance
        return value, float("nan"), float("nan")
    if all(len(s) < 2 or np.ptp(s) == 0 for s in ([a] if b is None else [a, b])):
        return value, value, value
    with warnings.catch_warnings():  # one sample without spread (every seed 1.0) is fine
        warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
        if b is None:
            ci = stats.ttest_1samp(a, 0.0).confidence_interval(0.95)
        else:
            ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    return value, float(ci.low), float(ci.high)


def format_interval(stat: tuple, digits: int = 2) -> str:
    """``value [low, high]`` of a :func:`t_interval` result (no interval, NaN: the value)."""
    value, low, high = stat
    f = f"{{:.{digits}f}}"
    if low != low:  # NaN: too few seeds for an interval
        return f.format(value)
    return f"{f.format(value)} [{f.format(low)}, {f.format(high)}]"


def mean_interval(
    values: Sequence[float], digits: int = 2, bounds: tuple[float, float] | None = None
) -> str:
    """``mean [low, high]``: the mean of ``values`` and its 95% Student's t interval (one
    value: the mean alone; all equal: a point interval), cut to ``bounds`` if given."""
    x = np.asarray(values, dtype=np.float64)
    f = f"{{:.{digits}f}}"
    if len(x) < 2:
        return f.format(x.mean())
    mean, low, high = t_interval(x, bounds=bounds)
    return f"{f.format(mean)} [{f.format(low)}, {f.format(high)}]"


def welch_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Welch's two-sided p-value of the difference of the means of ``x`` and ``y`` (NaN
    where :func:`t_interval` gives no interval: a sample of one value, or no spread)."""
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if min(len(a), len(b)) < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return float("nan")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def bh_q(pvalues: Sequence[float]) -> list[float]:
    """The Benjamini-Hochberg q-value of each p-value of a family of comparisons
    (``scipy.stats.false_discovery_control``); a NaN p is left out of the family and
    stays NaN."""
    p = np.asarray(pvalues, dtype=np.float64)
    q = np.full_like(p, np.nan)
    finite = np.isfinite(p)
    if finite.any():
        q[finite] = stats.false_discovery_control(p[finite])
    return [float(v) for v in q]
