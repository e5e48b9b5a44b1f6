"""Teams compared episode by episode on the same evaluation episodes (a paired comparison).

Each input is the output of ``needsrl evaluate ... --json --per-episode`` (one team, one
opponent, mean or sampled actions). Every file is compared with ``--baseline`` (e.g. the
scripted ``greedy_pursuit``): both must hold the same episodes (the same first ``seed`` and
count), so episode i is the same world, layout and start for both, and the difference of
episode i's outcomes carries none of the spread between episodes. Per file: each side's
success and team return, and the mean paired difference with its 95% paired t interval
(Student's t on the per-episode differences, ``needsrl.experiments.stats.t_interval``).
Over files (seeds of one config): the mean of their differences with a t interval over
seeds, since seeds, not episodes, are the samples of "this config minus the baseline".

Usage: ``python scripts/paired_episodes.py --baseline greedy.json s0.json s3.json ...``;
prints markdown.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from needsrl.experiments.stats import format_interval, mean_interval, t_interval

METRICS = {"success": ("success", 3, (-1.0, 1.0)), "team return": ("team_return", 1, None)}
"""Reported metric: (its key in ``per_episode``, digits, the range of a difference)."""


def load(path: Path) -> dict:
    """One ``evaluate --json --per-episode`` result, refused by name unless it is one."""
    try:
        result = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        sys.exit(f"{path}: not a readable JSON file ({err})")
    if isinstance(result, list):
        sys.exit(f"{path}: holds {len(result)} results; allowed: one (evaluate --actions mean)")
    if "per_episode" not in result:
        sys.exit(f"{path}: no per_episode outcomes; allowed: evaluate --json --per-episode")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("files", type=Path, nargs="+")
    args = parser.parse_args()
    base = load(args.baseline)
    rows, diffs = [], {name: [] for name in METRICS}
    for path in args.files:
        result = load(path)
        for key in ("seed", "episodes"):
            if result[key] != base[key]:
                sys.exit(
                    f"{path}: {key} {result[key]}, the baseline's {base[key]}; allowed: the "
                    "same episodes as the baseline"
                )
        cells = []
        for name, (key, digits, bounds) in METRICS.items():
            a = np.asarray(result["per_episode"][key])
            b = np.asarray(base["per_episode"][key])
            diffs[name].append(float(np.mean(a - b)))
            paired = format_interval(t_interval(a - b, bounds=bounds), digits)
            cells += [f"{a.mean():.{digits}f}", paired]
        rows.append(f"| {result.get('run', path)} | " + " | ".join(cells) + " |")
    n, seed = base["episodes"], base["seed"]
    print(f"Episodes: {n}, seeds {seed} to {seed + n - 1}. Baseline ({args.baseline}): ", end="")
    print(
        ", ".join(
            f"{name} {np.mean(base['per_episode'][key]):.{digits}f}"
            for name, (key, digits, _) in METRICS.items()
        )
    )
    print()
    print("| run | success | minus baseline (paired) | team return | minus baseline (paired) |")
    print("|---|---:|---:|---:|---:|")
    print("\n".join(rows))
    if len(args.files) > 1:
        over = [
            mean_interval(diffs[name], digits, bounds=bounds)
            for name, (_, digits, bounds) in METRICS.items()
        ]
        print(f"| mean over {len(args.files)} runs (t over runs) | | {over[0]} | | {over[1]} |")


if __name__ == "__main__":
    main()
