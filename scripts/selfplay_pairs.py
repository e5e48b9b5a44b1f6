"""Self-play against its sparring-trained twin, over every pair of configs (issue 9).

Each pair is two record folders (``needsrl archive``) of the same config, seeds and budget,
but for the team's sparring worlds: ``SELFPLAY=SPARRING``. The scores are read from the
per-seed ``needsrl bench contest`` reports kept in each folder (``contest-*.md``: the team
against each of :data:`OPPONENTS` on the training layouts, and ``greedy_pursuit`` against
the run's target), because one folder of the record (``occluded_selfplay``) lost its run
folders and has only those reports, whose per-run rows have one decimal. A seed scored in
more than one report must agree in all of them. A report of runs of several folders
(``bench contest`` labels them ``FOLDER/NAME``, e.g. a comparison with the twin kept
beside the runs) is not read: its rows need not be this folder's runs.

Against each opponent, per pair: each side's mean over seeds with its 95% t interval,
Welch's interval of the difference and its p value. Over pairs: the mean of the pairs'
differences with a t interval over pairs (each config one sample: seeds of one config
share its effect, so they are not independent samples of "self-play minus sparring");
pairs that share a sparring twin share its seeds' noise too, so their differences are
averaged into one sample per twin first.
Usage: ``python scripts/selfplay_pairs.py records/occluded_selfplay=records/occluded_lambda
...``; prints markdown."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from needsrl.experiments.stats import RATE, format_interval, mean_interval, t_interval, welch_p

OPPONENTS = ("evasive", "hide")
"""The scripted targets the teams are compared against: ``evasive``, the bar's (and the
sparring worlds' opponent, so the sparring team's own), and ``hide``, held out from both."""
LAYOUTS = "training layouts"
TARGET_ROW = ("greedy_pursuit vs its target", LAYOUTS)
ROW = re.compile(
    r"^\|\s*[^|/]*-s(\d+)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([-\d.]+)\s*\|\s*([-\d.]+)\s*\|"
)


def seed_scores(folder: Path, row: tuple[str, str]) -> dict[int, tuple[float, float]]:
    """``{seed: (success, team return)}`` of ``row`` (match, layouts) in the folder's reports."""
    reports = sorted(folder.glob("contest-*.md"))
    if not reports:
        raise SystemExit(f"{folder}: no contest-*.md report (needsrl bench contest's output)")
    scores: dict[int, tuple[float, float]] = {}
    for report in reports:
        for line in report.read_text().splitlines():
            m = ROW.match(line)
            if m is None or (m[2], m[3]) != row:
                continue
            seed, value = int(m[1]), (float(m[4]), float(m[5]))
            if scores.setdefault(seed, value) != value:
                raise SystemExit(
                    f"{report}: seed {seed} scored {value}, another report {scores[seed]}"
                )
    if not scores:
        raise SystemExit(f"{folder}: no '{row[0]}' row on the {row[1]} in its reports")
    return scores


def pair_row(selfplay: Path, sparring: Path, opponent: str) -> tuple[str, float]:
    """The pair's table row against ``opponent`` and its difference of mean team returns
    (self-play minus sparring)."""
    row = (f"team vs {opponent}", LAYOUTS)
    a, b = seed_scores(selfplay, row), seed_scores(sparring, row)
    seeds = sorted(set(a) & set(b))
    if not seeds:
        raise SystemExit(f"{selfplay} and {sparring}: no seed scored in both")
    ret_a, ret_b = [a[s][1] for s in seeds], [b[s][1] for s in seeds]
    suc_a, suc_b = [a[s][0] for s in seeds], [b[s][0] for s in seeds]
    target = seed_scores(selfplay, TARGET_ROW)
    diff = t_interval(ret_a, ret_b)
    per_seed = (
        " / ".join(f"{x:.1f}" for x in ret_a) + " vs " + " / ".join(f"{x:.1f}" for x in ret_b)
    )
    line = (
        f"| {selfplay.name} vs {sparring.name} | {', '.join(map(str, seeds))} | {per_seed} "
        f"| {mean_interval(ret_a, 1)} | {mean_interval(ret_b, 1)} "
        f"| {format_interval(diff, 1)}, p {welch_p(ret_a, ret_b):.2f} "
        f"| {mean_interval(suc_a, 2, RATE)} vs {mean_interval(suc_b, 2, RATE)} "
        f"| {mean_interval([target[s][0] for s in sorted(target)], 2, RATE)} |"
    )
    return line, diff[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pairs", nargs="+", help="SELFPLAY_RECORD=SPARRING_RECORD")
    args = parser.parse_args(argv)
    for pair in args.pairs:
        if pair.count("=") != 1:
            raise SystemExit(f"pair {pair!r}: expected SELFPLAY_RECORD=SPARRING_RECORD")
    folders = [tuple(Path(p) for p in pair.split("=")) for pair in args.pairs]
    lines = []
    for opponent in OPPONENTS:
        lines += [
            f"Against `{opponent}`, training layouts:",
            "",
            "| self-play vs sparring | seeds | team return, per seed | self-play [t] "
            "| sparring [t] | difference [Welch] | success, self-play vs sparring "
            "| its target: `greedy_pursuit`'s success (100 episodes) |",
            "|---|---|---|---:|---:|---:|---:|---:|",
        ]
        diffs = []
        by_twin: dict[Path, list[float]] = {}
        for selfplay, sparring in folders:
            line, diff = pair_row(selfplay, sparring, opponent)
            lines.append(line)
            diffs.append(diff)
            by_twin.setdefault(sparring.resolve(), []).append(diff)
        ahead = f"self-play ahead in {int(np.sum(np.asarray(diffs) > 0))} of {len(diffs)}."
        if len(by_twin) == len(diffs):
            over = (
                f"Over {len(diffs)} pairs, self-play minus sparring (mean of the pairs' "
                f"differences, t interval over pairs): {mean_interval(diffs, 1)}; {ahead}"
            )
        else:  # pairs of one twin share its seeds' noise: one sample per twin
            samples = [float(np.mean(d)) for d in by_twin.values()]
            over = (
                f"Over {len(diffs)} pairs of {len(samples)} sparring twins, self-play minus "
                "sparring (pairs that share a twin share its seeds, so their differences are "
                f"averaged into one sample first; t interval over twins): "
                f"{mean_interval(samples, 1)}; {ahead}"
            )
        lines += ["", over, ""]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
