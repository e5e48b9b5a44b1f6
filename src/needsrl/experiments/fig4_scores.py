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

The tables hold many such differences (opponents x metrics x variants), and at the 95%
level about one in twenty excludes zero by chance alone. So each difference also carries
Welch's p-value and its Benjamini-Hochberg q-value over the whole family (``stats.welch_p``,
``stats.bh_q``), and the report names the smallest p and which differences, if any, keep
q < 0.05.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from needsrl.experiments.stats import RATE, bh_q, format_interval, t_interval, welch_p

LABELS = {"all": "All-Needs", "own": "Own-Needs", "others": "Others-Needs", "none": "None-Needs"}
OPPONENT_LABELS = {"self": "its own learned target", "evasive": "`evasive`", "flee": "`flee`"}
METRICS = {
    "success_rate": ("success", RATE, (-1.0, 1.0), 2),
    "team_return": ("team return", None, None, 1),
}
"""metric -> (its name, bounds of a mean, bounds of a difference, digits)."""

Evaluations = Mapping[str, Sequence[Mapping[str, Mapping[str, float]]]]
"""variant -> one evaluation per seed: opponent -> metric -> value (``fig4.evaluations``)."""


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
                "all_minus_p": {
                    v: welch_p(values["all"], x) for v, x in values.items() if v != "all"
                },
            }
    # q over the whole family: every difference of every opponent and metric
    family = [(o, m, v) for o in out for m in out[o] for v in out[o][m]["all_minus_p"]]
    qs = bh_q([out[o][m]["all_minus_p"][v] for o, m, v in family])
    for (o, m, v), q in zip(family, qs, strict=True):
        out[o][m].setdefault("all_minus_q", {})[v] = q
    return out


def comparisons_markdown(scores: Mapping[str, Any]) -> str:
    """One paragraph on the family of differences: how many, the smallest p, and those
    that keep q < 0.05 after the Benjamini-Hochberg correction."""
    rows = [
        (by_metric[m]["all_minus_p"][v], by_metric[m]["all_minus_q"][v], o, m, v)
        for o, by_metric in scores.items()
        for m in by_metric
        for v in by_metric[m]["all_minus_p"]
    ]
    rows = [r for r in rows if r[0] == r[0]]  # NaN p: too few seeds or no spread
    if not rows:
        return "No difference above has a p-value (too few seeds or no spread).\n"
    p, q, *smallest = min(rows)
    kept = [_difference(*r[2:]) for r in sorted(rows) if r[1] < 0.05]
    return (
        f"**{len(rows)} differences** of All-Needs with another variant above (Welch). The "
        f"smallest p: {p:.3f} ({_difference(*smallest)}; Benjamini-Hochberg q = {q:.2f}). "
        f"Kept at q < 0.05 over the family: {'; '.join(kept) if kept else 'none'}.\n"
    )


def _difference(opponent: str, metric: str, variant: str) -> str:
    against = OPPONENT_LABELS.get(opponent, opponent)
    return f"{METRICS[metric][0]} against {against}, All-Needs minus {LABELS.get(variant, variant)}"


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
                cells.append(format_interval(by_metric[m]["variants"][v][:3], digits))
                diff = by_metric[m]["all_minus"].get(v)
                cells.append("" if diff is None else format_interval(diff, digits))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n" + comparisons_markdown(scores)
