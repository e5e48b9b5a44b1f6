"""Does a harder learned target go with a weaker team? Rank correlation over seeds (issue 9).

For every seed of the record folders given (``needsrl archive`` folders holding the per-seed
``needsrl bench contest`` reports, ``contest-*.md``, and ``target-vs-greedy-RUN.json`` from
``needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json``): the learned team's
return against ``evasive`` on the training layouts, and how hard its own learned target is
for the scripted ``greedy_pursuit`` team (that team's return and success against it over
the JSON's episodes, mean actions). Then Spearman's rank correlation
(``scipy.stats.spearmanr``) between the team's return and each hardness measure, once over
all the seeds pooled and once within configs (each folder's values less its own mean, so
that what differs between configs is taken out: a config that makes both sides strong is
not read as a seed that does).

The folders are named by group: ``--selfplay`` (no scripted opponent in any world) and
``--sparring`` (the team spars against ``evasive``); each group is correlated on its own.
Exploratory: it reads runs that were made to answer other questions, so a correlation here
is a hypothesis to test with a run made for it, not a finding.
Usage: ``python scripts/target_hardness.py --selfplay records/occluded_selfplay_ent ...
--sparring records/occluded_critic_ent ...`` (folders, not the ``.lock`` files beside
them); prints markdown."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

_PAIRS = Path(__file__).with_name("selfplay_pairs.py")
_spec = importlib.util.spec_from_file_location("selfplay_pairs", _PAIRS)
pairs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(pairs)

TEAM_ROW = ("team vs evasive", pairs.LAYOUTS)


def target_scores(folder: Path, seed: int) -> tuple[float, float] | None:
    """``(success, team return)`` of ``greedy_pursuit`` against the seed's learned target,
    mean actions; None when the folder has no such file."""
    path = folder / f"target-vs-greedy-base-s{seed}.json"
    if not path.exists():
        return None
    try:
        entries = json.loads(path.read_text())
        mean = [e for e in entries if e["actions"] == "mean"]
    except (json.JSONDecodeError, TypeError, KeyError) as err:
        raise SystemExit(f"{path}: not `needsrl evaluate --json` output ({err})") from err
    if len(mean) != 1:
        raise SystemExit(f"{path}: expected one entry with actions 'mean', found {len(mean)}")
    return float(mean[0]["success_rate"]), float(mean[0]["team_return"])


def group_rows(folders: list[Path]) -> list[tuple[str, int, float, float, float]]:
    """``(folder, seed, team return vs evasive, greedy's return, greedy's success)`` of every
    seed with both a contest report row and its target's file."""
    rows = []
    for folder in folders:
        team = pairs.seed_scores(folder, TEAM_ROW)
        for seed in sorted(team):
            target = target_scores(folder, seed)
            if target is not None:
                rows.append((folder.name, seed, team[seed][1], target[1], target[0]))
    return rows


def _within(values: np.ndarray, labels: list[str]) -> np.ndarray:
    """Each value less the mean of its folder's values."""
    out = values.astype(float).copy()
    for name in set(labels):
        idx = [i for i, x in enumerate(labels) if x == name]
        out[idx] -= out[idx].mean()
    return out


def correlations(rows: list[tuple[str, int, float, float, float]]) -> list[str]:
    """Markdown lines: Spearman's rho and p of the team's return against each measure."""
    labels = [r[0] for r in rows]
    team = np.array([r[2] for r in rows])
    lines = []
    for j, measure in ((3, "`greedy_pursuit`'s return against the target"),
                       (4, "`greedy_pursuit`'s success against the target")):  # fmt: skip
        x = np.array([r[j] for r in rows])
        pooled = stats.spearmanr(team, x)
        within = stats.spearmanr(_within(team, labels), _within(x, labels))
        lines.append(
            f"| {measure} | {len(rows)} seeds of {len(set(labels))} configs "
            f"| {pooled.statistic:+.2f} (p {pooled.pvalue:.3f}) "
            f"| {within.statistic:+.2f} (p {within.pvalue:.3f}) |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--selfplay", nargs="*", type=Path, default=[], help="record folders")
    parser.add_argument("--sparring", nargs="*", type=Path, default=[], help="record folders")
    args = parser.parse_args(argv)
    if not args.selfplay and not args.sparring:
        raise SystemExit("--selfplay / --sparring: give at least one record folder")
    out = []
    for group, folders in (("self-play", args.selfplay), ("sparring", args.sparring)):
        if not folders:
            continue
        rows = group_rows(folders)
        out += [
            f"{group}: per seed, the team's return against `evasive` (training layouts) and "
            "`greedy_pursuit` against the seed's own target",
            "",
            "| config | seed | team vs `evasive`: return | greedy vs target: return "
            "| greedy vs target: success |",
            "|---|---:|---:|---:|---:|",
        ]
        out += [f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.3f} |" for r in rows]
        out += [""]
        if len(rows) < 4:
            out += [f"{group}: {len(rows)} seeds, too few for a rank correlation", ""]
            continue
        out += [
            f"{group}: Spearman's rho of the team's return against `evasive` with",
            "",
            "| measure | seeds | pooled | within configs |",
            "|---|---|---:|---:|",
            *correlations(rows),
            "",
        ]
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
