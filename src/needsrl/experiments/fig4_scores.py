"""``scores.md`` of ``needsrl reproduce fig4``: each variant's evaluations over seeds, and
All-Needs against each other variant, per opponent.

The claims (:mod:`needsrl.experiments.claims`) are the paper's, stated on the curves
against the learning target and on success against each run's own target. A reader asks
more plainly whether the needs help: this table gives, for every opponent of Fig. 4c (each
run's own learned target, then the scripted ``evasive`` and ``flee``, which no run trained
against but ``evasive``'s sparring worlds), every variant's mean success and team return
with their 95% Student's t intervals over seeds, and All-Needs minus each other variant
with Welch's interval (``stats.t_interval``). An interval that includes zero says the
seeds cannot tell the two apart.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from needsrl.experiments.stats import RATE, t_interval

LABELS = {"all": "All-Needs", "own": "Own-Needs", "others": "Others-Needs", "none": "None-Needs"}
OPPONENT_LABELS = {"self": "its own learned target", "evasive": "`evasive`", "flee": "`flee`"}
METRICS = {
    "success_rate": ("success", RATE, (-1.0, 1.0), 2),
    "team_return": ("team return", None, None, 1),
}
"""metric -> (its name, bounds of a mean, bounds of a difference, digits)."""

Evaluations = Mapping[str, Sequence[Mapping[str, Mapping[str, float]]]]
"""variant -> one evaluation per seed: opponent -> metric -> value (``fig4.evaluations``)."""


def _fmt(stat: tuple, digits: int) -> str:
    value, low, high = stat
    f = f"{{:.{digits}f}}"
    if low != low:  # NaN: too few seeds for an interval
        return f.format(value)
    return f"{f.format(value)} [{f.format(low)}, {f.format(high)}]"


def fig4_scores(evals: Evaluations, opponents: Sequence[str]) -> dict[str, Any]:
    """Per opponent and metric: each variant's ``(mean, low, high)`` and seeds, and All-Needs
    minus each other variant (Welch)."""
    out: dict[str, Any] = {}
    for o in opponents:
        out[o] = {}
        for metric, (_, bounds, diff_bounds, _) in METRICS.items():
            values = {v: [e[o][metric] for e in runs] for v, runs in evals.items()}
            out[o][metric] = {
                "variants": {v: [*t_interval(x, bounds=bounds), x] for v, x in values.items()},
                "all_minus": {
                    v: list(t_interval(values["all"], x, bounds=diff_bounds))
                    for v, x in values.items()
                    if v != "all"
                },
            }
    return out


def scores_markdown(scores: Mapping[str, Any]) -> str:
    """The tables of :func:`fig4_scores`, one per opponent."""
    lines = []
    for o, by_metric in scores.items():
        lines += [f"**Against {OPPONENT_LABELS.get(o, o)}** (mean over seeds [95% t interval])", ""]
        head = "| variant | seeds | " + " | ".join(
            f"{METRICS[m][0]} | All-Needs minus it [Welch]" for m in METRICS
        )
        lines += [head + " |", "|---|---:|" + "---:|---:|" * len(METRICS)]
        variants = by_metric["success_rate"]["variants"]
        for v in variants:
            cells = [LABELS.get(v, v), str(len(variants[v][3]))]
            for m, (_, _, _, digits) in METRICS.items():
                cells.append(_fmt(by_metric[m]["variants"][v][:3], digits))
                diff = by_metric[m]["all_minus"].get(v)
                cells.append("" if diff is None else _fmt(diff, digits))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
