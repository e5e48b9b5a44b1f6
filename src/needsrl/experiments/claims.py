"""The claims of the paper's Fig. 4, each as a measured statistic, an interval and a verdict.

Every interval is a 95% interval over seeds. For a mean, or a difference between two
variants' means (independent seeds), it is Student's t (one sample) or Welch's t
(``scipy.stats.ttest_1samp`` / ``ttest_ind(equal_var=False)``): with 3 to 5 seeds a
percentile bootstrap is far too narrow (two normal samples of equal mean, 400 trials: its
interval of the difference excluded zero in 22% of them at 3 seeds each and 12% at 5,
against the nominal 5%). The spread claim's difference of standard deviations has no t
interval and keeps the percentile bootstrap (``scipy.stats.bootstrap``), as do the
figures' bands. A verdict is ``reproduced`` when the interval lies on the claim's side of
zero (or of the threshold), ``not reproduced`` when it lies wholly on the other side, and
``inconclusive`` otherwise. With fewer than ``MIN_SEEDS`` seeds in any variant every
verdict is ``inconclusive``: a t interval from two seeds rests on one degree of freedom
and on the seeds being normal, which two values cannot check.

Definitions (the paper states the claims in words only; these are ours):

- *final return*: a run's mean team return over the last ``FINAL_FRACTION`` of its logged
  updates.
- *threshold* ``tau``: 90% of the way from the start (the mean first logged return over
  every run) to All-Needs' mean final return: "reaching All-Needs' level".
- *env-steps to converge*: the first logged env-step at which a run's return, smoothed
  over ``SMOOTH`` updates, reaches ``tau``; a run that never does counts the whole budget
  (censored, which favours no variant).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from scipy import stats

from needsrl.experiments.stats import t_interval

FINAL_FRACTION = 0.1
"""The tail of a curve whose mean is its final return."""
SMOOTH = 10
"""Updates in the moving average used to find when a curve reaches the threshold."""
MIN_SEEDS = 3
"""Seeds per variant below which no claim gets a verdict (the module doc says why)."""
REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"


@dataclass(frozen=True)
class Claim:
    """One claim of Fig. 4 as measured."""

    claim: str
    """The paper's claim, in words."""
    statistic: str
    """What was measured, in words."""
    value: float
    """The measured statistic (over seeds)."""
    low: float
    """The lower end of its 95% interval."""
    high: float
    """The upper end."""
    verdict: str
    """reproduced, not reproduced or inconclusive."""


def interval(samples: Sequence[Sequence[float]], statistic: Callable[..., Any]) -> tuple:
    """``(value, low, high)``: the statistic of the samples and its 95% percentile bootstrap
    interval; samples without spread give a point interval, and a sample of one value
    (one seed of a variant, while the others have more) none: NaN, as a resampling of it
    says nothing (and a spread of one value is itself undefined)."""
    arrays = [np.asarray(s, dtype=np.float64) for s in samples]
    with warnings.catch_warnings():  # the spread of one value: NaN, said by the docstring
        warnings.simplefilter("ignore", RuntimeWarning)
        value = float(statistic(*arrays, axis=-1))
    if any(len(a) < 2 for a in arrays) and len({len(a) for a in arrays}) > 1:
        return value, float("nan"), float("nan")
    if all(len(a) < 2 or np.ptp(a) == 0 for a in arrays):
        return value, value, value
    res = stats.bootstrap(
        arrays,
        statistic,
        n_resamples=10_000,
        method="percentile",
        vectorized=True,
        paired=False,
        random_state=0,
    )
    return value, float(res.confidence_interval.low), float(res.confidence_interval.high)


def sample_mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean along ``axis``, in the form ``scipy.stats.bootstrap`` vectorises."""
    return x.mean(axis)


def _std_diff(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return x.std(axis, ddof=1) - y.std(axis, ddof=1)


def verdict(low: float, high: float, above: float = 0.0) -> str:
    """Reproduced if the interval lies above ``above``, not if below, else inconclusive."""
    if low > above:
        return REPRODUCED
    if high < above:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def final_return(returns: np.ndarray) -> float:
    """The mean of a curve's last ``FINAL_FRACTION`` (at least one point)."""
    tail = max(1, int(round(len(returns) * FINAL_FRACTION)))
    return float(np.mean(returns[-tail:]))


def steps_to(steps: np.ndarray, returns: np.ndarray, tau: float) -> float:
    """The first env-step at which the smoothed curve reaches ``tau`` (censored at the
    last step when it never does)."""
    w = min(SMOOTH, len(returns))
    smooth = np.convolve(returns, np.ones(w) / w, mode="valid")
    hit = np.flatnonzero(smooth >= tau)
    return float(steps[hit[0] + w - 1]) if len(hit) else float(steps[-1])


def _worst(claims: list[Claim]) -> Claim:
    """The comparison that decides an "all of them" claim: the smallest margin."""
    return min(claims, key=lambda c: -np.inf if np.isnan(c.low) else c.low)  # NaN: no margin


def fig4_claims(
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]],
    success: dict[str, list[float]],
) -> list[Claim]:
    """The five claims from per-variant curves (one ``(steps, team returns)`` per seed)
    and per-variant success rates (one per seed). Variants: all, own, others, none."""
    for v in ("all", "own", "others", "none"):
        if v not in curves or v not in success:
            raise ValueError(f"fig4_claims: no runs of variant {v!r}")
    claims = _measure(curves, success)
    seeds = min(len(runs) for runs in [*curves.values(), *success.values()])
    if seeds >= MIN_SEEDS:
        return claims
    note = f" ({seeds} seed{'s' * (seeds != 1)} a variant: a verdict needs at least {MIN_SEEDS})"
    return [replace(c, statistic=c.statistic + note, verdict=INCONCLUSIVE) for c in claims]


def _measure(
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]],
    success: dict[str, list[float]],
) -> list[Claim]:
    final = {v: [final_return(r) for _, r in runs] for v, runs in curves.items()}
    start = float(np.mean([r[0] for runs in curves.values() for _, r in runs]))
    tau = start + 0.9 * (np.mean(final["all"]) - start)
    to_tau = {v: [steps_to(s, r, tau) for s, r in runs] for v, runs in curves.items()}
    others = [v for v in curves if v != "all"]
    out = []

    best = [Claim("", "", *t_interval(final["all"], final[v]), "") for v in others]
    w = _worst(best)
    out.append(
        Claim(
            "All-Needs has the highest accumulated reward",
            "final team return, All-Needs minus the best other variant",
            w.value,
            w.low,
            w.high,
            verdict(w.low, w.high),
        )
    )
    fast = [Claim("", "", *t_interval(to_tau[v], to_tau["all"]), "") for v in others]
    w = _worst(fast)
    out.append(
        Claim(
            "All-Needs converges fastest",
            f"env-steps to reach tau = {tau:.1f} (90% of All-Needs' rise), the nearest other "
            "variant minus All-Needs",
            w.value,
            w.low,
            w.high,
            verdict(w.low, w.high),
        )
    )
    v, lo, hi = t_interval(final["none"])
    out.append(
        Claim(
            "None-Needs fails to converge",
            f"None-Needs' final team return below tau = {tau:.1f} (tau minus it)",
            tau - v,
            tau - hi,
            tau - lo,
            verdict(tau - hi, tau - lo),
        )
    )
    slow = t_interval(to_tau["others"], to_tau["all"])
    spread = interval((final["others"], final["all"]), _std_diff)
    both = [verdict(slow[1], slow[2]), verdict(spread[1], spread[2])]
    joint = (
        REPRODUCED
        if both == [REPRODUCED] * 2
        else NOT_REPRODUCED
        if NOT_REPRODUCED in both
        else INCONCLUSIVE
    )
    out.append(
        Claim(
            "Others-Needs rises slowly and varies across seeds",
            "env-steps to tau, Others-Needs minus All-Needs (the spread: std of final return "
            f"over seeds, Others minus All = {spread[0]:.1f} [{spread[1]:.1f}, {spread[2]:.1f}])",
            *slow,
            joint,
        )
    )
    v, lo, hi = t_interval(success["own"], success["others"], bounds=(-1.0, 1.0))
    out.append(
        Claim(
            "Own-Needs' mean success is above Others-Needs'",
            "success rate over the evaluation episodes, Own-Needs minus Others-Needs",
            v,
            lo,
            hi,
            verdict(lo, hi),
        )
    )
    return out


def claims_markdown(claims: list[Claim]) -> str:
    """The claims table as markdown."""
    lines = [
        "| claim (Fig. 4) | statistic | value [95% interval] | verdict |",
        "|---|---|---:|---|",
    ]
    for c in claims:
        lines.append(
            f"| {c.claim} | {c.statistic} | {c.value:.3g} [{c.low:.3g}, {c.high:.3g}] | "
            f"**{c.verdict}** |"
        )
    return "\n".join(lines)


def claims_json(claims: list[Claim]) -> list[dict[str, Any]]:
    """The claims as JSON-ready dicts."""
    return [asdict(c) for c in claims]
