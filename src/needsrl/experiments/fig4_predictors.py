"""``predictors.md`` of ``needsrl reproduce fig4``: does a needs predictor learn more than
the average?

Each robot that reads an aligned prediction of the other side's needs (the team in All- and
Others-Needs, the target in every variant) logs, per update, the prediction's mean
absolute error against the labels of the rollout (``losses/ROBOT/needs_mae``, taken before
the update fits them) beside the error of always predicting that rollout's mean label
(``losses/ROBOT/needs_mae_mean_label``, fit in-sample: the baseline's best case). A
predictor that only learned the average scores a ratio near 1; one that reads the episode,
below 1. Per variant and robot, over the last quarter of each run's updates: both errors
and their ratio, the mean over seeds with its 95% Student's t interval
(``stats.t_interval``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from needsrl.experiments.fig4_scores import LABELS
from needsrl.experiments.stats import t_interval

ERROR = "losses/{}/needs_mae"
BASELINE = "losses/{}/needs_mae_mean_label"
LAST = 0.25
"""The share of a run's updates, at its end, that its errors are averaged over."""

Logs = Sequence[Sequence[Mapping[str, float]]]
"""One metrics log per seed (``training.logger.read_metrics``)."""


def run_errors(log: Sequence[Mapping[str, float]]) -> dict[str, tuple[float, float]]:
    """Robot -> (prediction error, mean-label baseline), each averaged over the last
    quarter of the log's updates that logged it; robots without a predictor are absent."""
    out = {}
    robots = {k.split("/")[1] for rec in log for k in rec if k.endswith("/needs_mae")}
    for robot in sorted(robots):
        rows = [r for r in log if ERROR.format(robot) in r and BASELINE.format(robot) in r]
        tail = rows[int(len(rows) * (1 - LAST)) :] or rows[-1:]
        out[robot] = (
            float(np.mean([r[ERROR.format(robot)] for r in tail])),
            float(np.mean([r[BASELINE.format(robot)] for r in tail])),
        )
    return out


def predictor_errors(logs: Mapping[str, Logs]) -> dict[str, dict[str, dict[str, Any]]]:
    """Variant -> robot -> ``{"error"|"baseline"|"ratio": [mean, low, high, per seed]}``."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for variant, runs in logs.items():
        per_seed = [run_errors(log) for log in runs]
        robots = sorted({robot for errors in per_seed for robot in errors})
        out[variant] = {}
        for robot in robots:
            pairs = [errors[robot] for errors in per_seed if robot in errors]
            values = {
                "error": [e for e, _ in pairs],
                "baseline": [b for _, b in pairs],
                "ratio": [e / b for e, b in pairs],
            }
            out[variant][robot] = {k: [*t_interval(x), x] for k, x in values.items()}
    return out


def predictors_markdown(errors: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> str:
    """The table of :func:`predictor_errors`, one row per variant and robot."""
    lines = [
        "**What the needs predictors learn** (last quarter of each run's updates; mean over "
        "seeds [95% t interval])",
        "",
        "| variant | robot | seeds | prediction's error (MAE) | mean-label baseline | "
        "error / baseline |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for variant, robots in errors.items():
        for robot, stats in robots.items():
            cells = [LABELS.get(variant, variant), robot, str(len(stats["ratio"][3]))]
            for key in ("error", "baseline", "ratio"):
                value, low, high, seeds = stats[key]
                interval = f" [{low:.3f}, {high:.3f}]" if len(seeds) > 1 else ""
                cells.append(f"{value:.3f}{interval}")
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
