"""Intervals for claims over seeds or episodes (``scipy.stats.bootstrap``, not hand-rolled)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import stats


def mean_interval(values: Sequence[float], seed: int = 0, digits: int = 2) -> str:
    """``mean [low, high]``: a 95% percentile bootstrap interval over ``values`` (one
    value: the mean alone; all equal: a point interval)."""
    x = np.asarray(values, dtype=np.float64)
    f = f"{{:.{digits}f}}"
    if len(x) < 2 or np.ptp(x) == 0:
        point = f.format(x.mean())
        return point if len(x) < 2 else f"{point} [{point}, {point}]"
    ci = stats.bootstrap(
        (x,), np.mean, n_resamples=10_000, method="percentile", random_state=seed
    ).confidence_interval
    return f"{f.format(x.mean())} [{f.format(ci.low)}, {f.format(ci.high)}]"
