"""``needsrl crossplay SWEEP``: every run's team against every run's learned target.

The runs of a sweep folder (``NAME-sSEED``, see :mod:`needsrl.experiments.sweep`) meet in
a team x target matrix: each pair plays the same evaluation episodes (seeds from
``EVAL_SEED``, mean actions, last checkpoints) in the team run's world. The diagonal is a
run against its own target. Pairs are cached in ``SWEEP/crossplay.json`` and reused while
both runs' checkpoints and the episode count are unchanged, so a long matrix can stop and
go on. The report groups runs by variant (the name without ``-sSEED``): per variant pair,
the mean over its team runs (each averaged over the target variant's runs first: the seed
pairs share runs, the team runs are independent) with a 95% Student's t interval
(``stats.mean_interval``), as a markdown table and a heat map of the team return.
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from needsrl.configs import InputError, write_text_atomic
from needsrl.experiments.evaluate import evaluate_run, load_run
from needsrl.experiments.records import is_record
from needsrl.experiments.stats import BOUNDS, mean_interval

CACHE = "crossplay.json"
METRICS = ("success_rate", "tracked_fraction", "team_return")
"""What each pair reports (the summary of its evaluation episodes)."""
_SEEDED = re.compile(r"^(?P<variant>.+)-s(?P<seed>\d+)$")


def sweep_runs(folder: str | Path) -> list[Path]:
    """The run folders of a sweep (a config and a checkpoint each), sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"crossplay: {folder} is not a folder; allowed: a sweep's out folder")
    runs = sorted(
        p
        for p in folder.iterdir()
        if (p / "checkpoint.pt").is_file() and (p / "config.yaml").is_file()
    )
    if records := sorted(p.name for p in folder.iterdir() if is_record(p)):
        raise InputError(
            f"{folder}: {', '.join(records)} are run records (needsrl archive), which keep no "
            "networks; this needs every run's folder (or a sweep folder without records)"
        )
    if not runs:
        raise InputError(f"crossplay: {folder} holds no run folders (config.yaml + checkpoint.pt)")
    return runs


def variant(run: Path) -> str:
    """A run's variant: its folder name without the ``-sSEED`` the sweep appends."""
    m = _SEEDED.match(run.name)
    return m["variant"] if m else run.name


def _stamp(run: Path) -> int:
    """What invalidates a cached pair: the run's env-steps (it trained on)."""
    return int(load_run(run)[1]["counters"]["env_steps"])


def crossplay_matrix(
    folder: str | Path, episodes: int = 100, progress: bool = True
) -> list[dict[str, Any]]:
    """One row per (team run, target run) pair: both names, variants and the metrics."""
    folder = Path(folder)
    runs = sweep_runs(folder)
    stamps = {r.name: _stamp(r) for r in runs}
    cache_path = folder / CACHE
    try:
        cache = json.loads(cache_path.read_text())
    except (OSError, ValueError):  # missing, or torn: every pair is scored again
        cache = {}
    if not isinstance(cache, dict):
        cache = {}  # a cache never holds the only copy of anything
    rows = []
    pairs = [(t, g) for t in runs for g in runs]
    for team, target in tqdm(pairs, desc="cross-play pairs", disable=not progress):
        key = f"{team.name} | {target.name}"
        stamp = [episodes, stamps[team.name], stamps[target.name]]
        hit = cache.get(key)
        valid = isinstance(hit, dict) and all(m in hit for m in METRICS)
        if not valid or hit.get("stamp") != stamp:
            result = evaluate_run(team, episodes, target_from=target)
            hit = {"stamp": stamp, **{m: result[m] for m in METRICS}}
            cache[key] = hit
            write_text_atomic(cache_path, json.dumps(cache, indent=1))
        rows.append(
            {
                "team_run": team.name,
                "target_run": target.name,
                "team_variant": variant(team),
                "target_variant": variant(target),
                **{m: hit[m] for m in METRICS},
            }
        )
    return rows


def _grouped(rows: list[dict[str, Any]], metric: str) -> dict[tuple[str, str], list[float]]:
    """Per (team variant, target variant): one value per team run, its mean over the
    variant's target runs. The seed pairs of a cell share runs (n team runs x m targets),
    so they are not independent samples; the team runs are."""
    per_team: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for r in rows:
        per_team[r["team_variant"], r["target_variant"], r["team_run"]].append(r[metric])
    out: dict[tuple[str, str], list[float]] = defaultdict(list)
    for (team, target, _), values in per_team.items():
        out[team, target].append(float(np.mean(values)))
    return out


def heat_map(rows: list[dict[str, Any]], path: str | Path, metric: str = "team_return") -> None:
    """A variant x variant heat map of ``metric`` (mean over team runs), saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    teams = sorted({r["team_variant"] for r in rows})
    targets = sorted({r["target_variant"] for r in rows})
    grouped = _grouped(rows, metric)
    grid = np.array([[np.mean(grouped[t, g]) for g in targets] for t in teams])
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(targets), 1.2 + 0.8 * len(teams)))
    image = ax.imshow(grid, cmap="viridis")
    ax.set_xticks(range(len(targets)), targets, rotation=30, ha="right")
    ax.set_yticks(range(len(teams)), teams)
    ax.set_xlabel("target (variant)")
    ax.set_ylabel("team (variant)")
    for i in range(len(teams)):
        for j in range(len(targets)):
            ax.text(j, i, f"{grid[i, j]:.1f}", ha="center", va="center", color="w", fontsize=8)
    fig.colorbar(image, ax=ax, label=metric.replace("_", " "))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def crossplay_report(rows: list[dict[str, Any]], episodes: int) -> str:
    """The matrix as markdown: per variant pair, each metric's mean [95% interval]."""
    lines = [
        f"Cross-play: {episodes} evaluation episodes per pair (seeds from 1,000,000), mean "
        "actions, last checkpoints, in the team run's world. Per team variant x target "
        "variant: the mean over its team runs, each averaged over the target variant's runs "
        "[95% Student's t interval over team runs].",
        "",
        "| team | target | team runs | success | tracked fraction | team return |",
        "|---|---|---:|---:|---:|---:|",
    ]
    by_metric = {m: _grouped(rows, m) for m in METRICS}
    for t, g in sorted(by_metric["team_return"]):
        cells = [mean_interval(by_metric[m][t, g], bounds=BOUNDS.get(m)) for m in METRICS]
        lines.append(
            f"| {t} | {g} | {len(by_metric['team_return'][t, g])} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines)


def run_crossplay(folder: str | Path, episodes: int = 100, progress: bool = True) -> str:
    """Fill the matrix, write ``crossplay.md`` and ``crossplay.png`` beside the runs."""
    folder = Path(folder)
    rows = crossplay_matrix(folder, episodes, progress)
    report = crossplay_report(rows, episodes)
    write_text_atomic(folder / "crossplay.md", report + "\n")
    heat_map(rows, folder / "crossplay.png")
    return report


__all__ = ["crossplay_matrix", "crossplay_report", "heat_map", "run_crossplay", "sweep_runs"]
