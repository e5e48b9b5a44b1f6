"""Training curves of runs side by side, by windows of env-steps (issue 9's probes: a run
against the same config's run with one field changed, at the same seed and budget).
Usage: ``python scripts/compare_curves.py RUN [RUN ...] [--window 200000]
[--metric charts/team_return_sparring ...]``. A run is a run folder or its record
(``needsrl archive``). Prints one markdown table per metric: a row per run, a column per
window, each the mean of the metric's logged values in that window ("-" where the run has
none)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from needsrl.configs import InputError
from needsrl.experiments.fig4 import read_curves

METRICS = [
    "charts/team_return_sparring",
    "charts/success_rate_sparring",
    "charts/return_uav_0_sparring",
    "charts/return_ugv_0_sparring",
    "charts/team_return",
]


def _curve(run: Path, metric: str) -> tuple[np.ndarray, np.ndarray] | None:
    """``(env-steps, values)`` of one metric, or None if the run never logged it (a
    self-play run has no sparring metrics)."""
    try:
        return read_curves(run, [metric])[metric]
    except InputError as err:
        if not (run / "config.yaml").is_file():
            raise  # not a run at all: say so
        print(f"({err})", file=sys.stderr)
        return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--window", type=int, default=200_000, help="env-steps per column")
    parser.add_argument("--metric", nargs="+", default=METRICS)
    args = parser.parse_args()
    if args.window < 1:
        parser.error(f"--window: got {args.window}; allowed: env-steps >= 1")
    try:
        curves = {run: {m: _curve(run, m) for m in args.metric} for run in args.runs}
    except InputError as err:
        parser.error(str(err))
    ends = [float(c[0][-1]) for by_metric in curves.values() for c in by_metric.values() if c]
    if not ends:
        parser.error(f"none of {args.runs} logged any of {args.metric}")
    last = max(ends)
    edges = np.arange(0, last + args.window, args.window)
    head = " | ".join(f"{int(hi) // 1000}k" for hi in edges[1:])
    for m in args.metric:
        print(f"\n{m}, mean per window of {args.window:,} env-steps (ending at):\n")
        print(f"| run | {head} |")
        print("|---|" + "---:|" * (len(edges) - 1))
        for run, by_metric in curves.items():
            steps, values = by_metric[m] or (np.zeros(0), np.zeros(0))
            cells = []
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                inside = (steps > lo) & (steps <= hi)
                cells.append(f"{values[inside].mean():.2f}" if inside.any() else "-")
            print(f"| {run} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
