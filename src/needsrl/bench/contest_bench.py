"""``needsrl bench contest``: trained runs scored on what they never trained on.

For each run: its team (last checkpoint, mean actions) against every scripted target, on
the run's own layout distribution and on unseen layout families (:data:`LAYOUT_FAMILIES`);
its trained target against the scripted ``greedy_pursuit`` team (how much it evades; the
default target spars with ``intercept``, never with ``greedy_pursuit``). The scripted team's
scores on the same episodes stand beside them as the yardstick. All episodes use the
evaluation seeds (``EVAL_SEED`` on): no run trained or was selected on them, and best.pt is
not used (it is selected against ``select_target``, one of the targets here), so every
number is of the last networks. Runs named ``NAME-sSEED`` are also summarised per ``NAME``
over their seeds: the mean and a 95% Student's t interval (``stats.mean_interval``), of the
scores and of their margin over the scripted team. Runs of two sweeps share names
(``base-s0``), so a name given by runs of more than one folder is labelled ``FOLDER/NAME``.
With more than one group, each later group is compared with the first by Welch's
interval: ``needsrl bench contest --runs A/base-s0 A/base-s1 ... B/base-s0 ...``.
"""

from __future__ import annotations

import json
import os
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

from needsrl.bench.env_bench import machine
from needsrl.configs import apply_overrides, cached_json, load_yaml, to_dict
from needsrl.experiments.episodes import NEED_TERMS
from needsrl.experiments.evaluate import evaluate_run, evaluate_scripted, load_run
from needsrl.experiments.records import CONTEST_FILE, counters
from needsrl.experiments.stats import RATE, format_interval, mean_interval, t_interval, welch_p
from needsrl.training.config import TrainConfig

LAYOUT_FAMILIES: dict[str, dict[str, Any]] = {
    "dense": {"n_obstacles": 28},
    "large": {"arena_size": 60.0, "n_obstacles": 36},
    "tall, big blocks": {"tall_fraction": 0.9, "obstacle_side": (2.5, 4.0)},
}
"""Unseen layout families (overrides of the run's world): 75% more obstacles in the same
arena; a 60 m arena at the same obstacle density; nearly every block tall and larger."""

TRAINING = "training layouts"
TARGETS = ("evasive", "random_walk", "to_destination", "hide")
"""The scripted targets a team is scored against (``flee`` is a bound, not an opponent;
``hide``, added on 2026-12-21, is held out: no run before it was chosen with it in view)."""


_SCRIPTED: dict[str, dict[str, Any]] = {}
"""The scripted team's results by (target, episodes, world): the same for every run of a
world, so scored once per process."""


def _scripted(target: str, episodes: int, env: Any) -> dict[str, Any]:
    key = json.dumps([target, episodes, to_dict(env)], sort_keys=True)
    if key not in _SCRIPTED:
        _SCRIPTED[key] = evaluate_scripted("greedy_pursuit", target, episodes, env)
    return _SCRIPTED[key]


def contest_results(run: Path, episodes: int) -> list[dict[str, Any]]:
    """One row per match of one run: the learned side's and the scripted team's scores.

    Kept in ``RUN/contest.json`` and reused while the run's final env-steps and
    ``episodes`` are the same, so scoring many runs can stop and go on. A run record keeps
    the file (``records.CACHES``): a run scored before it was archived is scored again from
    its record, without its networks.
    """
    key = {"episodes": episodes, "env_steps": counters(run)["env_steps"], "version": 2}
    cache = Path(run) / CONTEST_FILE

    def compute() -> list[dict[str, Any]]:
        cfg, _ = load_run(run)
        rows = []
        worlds = {TRAINING: {}} | LAYOUT_FAMILIES
        for world, overrides in worlds.items():
            for target in TARGETS:
                if world != TRAINING and target != "evasive":
                    continue  # the unseen families: against evasive only (the slowest to run)
                learned = evaluate_run(run, episodes, target, env_overrides=overrides)
                env = apply_overrides(cfg.env, overrides) if overrides else cfg.env
                scripted = _scripted(target, episodes, env)
                rows.append(_row(run, f"team vs {target}", world, learned, scripted))
        if cfg.target in ("learn", "frozen"):
            target = evaluate_run(run, episodes, team="greedy_pursuit")
            evasive = _scripted("evasive", episodes, cfg.env)
            rows.append(_row(run, "greedy_pursuit vs its target", TRAINING, target, evasive))
        return rows

    # Named as the run is now: a folder renamed, or linked under another name, since it
    # was scored is reported (and grouped over seeds) under the name it is given.
    return [{**r, **_names(run)} for r in cached_json(cache, key, compute, "rows")]


def _names(run: Path) -> dict[str, str]:
    """A run's name, its group over seeds (the name without ``-sSEED``) and the absolute
    path of the folder that holds it, as given (a linked run: the folder the link is in)."""
    path = Path(os.path.abspath(run))  # not resolved: a link is named as it is given
    name = path.name
    return {"run": name, "group": re.sub(r"-s\d+$", "", name), "folder": str(path.parent)}


def label_groups(results: list[dict[str, Any]]) -> None:
    """Sets each row's ``label`` (its run) and ``group_label``: the name, or ``FOLDER/NAME``
    where runs of more than one folder give the same group name (two sweeps' ``base``),
    with as many of the folder's trailing path parts as tell the folders apart."""
    folders: dict[str, set[str]] = defaultdict(set)
    for r in results:
        folders[r["group"]].add(r["folder"])
    short = {g: _tails(f) for g, f in folders.items() if len(f) > 1}
    for r in results:
        tail = short.get(r["group"], {}).get(r["folder"])
        r["label"] = f"{tail}/{r['run']}" if tail else r["run"]
        r["group_label"] = f"{tail}/{r['group']}" if tail else r["group"]


def _tails(folders: set[str]) -> dict[str, str]:
    """Each folder's shortest trailing path that no other folder of ``folders`` ends with."""
    parts = {f: Path(f).parts for f in folders}
    out = {}
    for f, mine in parts.items():
        others = [q for g, q in parts.items() if g != f]
        k = next(k for k in range(1, len(mine) + 1) if all(q[-k:] != mine[-k:] for q in others))
        out[f] = "/".join(mine[-k:]).lstrip("/")
    return out


def _row(run: Path, match: str, world: str, learned: dict, scripted: dict) -> dict[str, Any]:
    return {
        **_names(run),
        "match": match,
        "layouts": world,
        "success": learned["success_rate"],
        "team_return": learned["team_return"],
        "scripted_success": scripted["success_rate"],
        "scripted_return": scripted["team_return"],
        "ugv_sees": learned["in_view_fraction"]["ugv_0"],
        "uav_sees": learned["in_view_fraction"]["uav_0"],
        "terms": learned.get("team_terms"),
        "scripted_terms": scripted.get("team_terms"),
    }


def _sees(row: dict[str, Any]) -> str:
    """``UAV / UGV`` in-view fractions (rows scored before they were kept: a dash)."""
    if "ugv_sees" not in row:
        return "-"
    return f"{row['uav_sees']:.3f} / {row['ugv_sees']:.3f}"


def _terms(terms: dict[str, float] | None) -> str:
    """The team return split by need (Eqs. 1-3 with their weights, both robots summed), as
    ``E / R / G``; rows scored before the split was kept: a dash."""
    if not terms:
        return "-"
    return " / ".join(f"{terms[k]:.1f}" for k in NEED_TERMS)


def world_kinds(cfg: TrainConfig) -> str:
    """The run's training worlds by opponent, e.g. ``sparring 8 / target sparring 0 of 32
    worlds``; with the opponent pool, its past-target and past-team worlds too."""
    kinds = f"sparring {cfg.sparring_worlds} / target sparring {cfg.target_sparring_worlds}"
    if cfg.pool_worlds:
        kinds += f" / past target {cfg.pool_worlds} / past team {cfg.pool_worlds}"
    return f"{kinds} of {cfg.num_envs} worlds"


def run_contest_bench(runs: list[Path], episodes: int = 100) -> str:
    """Per-run rows of :func:`contest_results`, then the per-group summary over seeds."""
    results = [row for run in runs for row in contest_results(run, episodes)]
    label_groups(results)
    lines = [
        f"Machine: {machine()}",
        "",
        f"{episodes} evaluation episodes per cell (seeds from 1,000,000), mean actions, last "
        "checkpoint. Scripted: the greedy_pursuit team on the same episodes (for the target's "
        "row: greedy_pursuit vs evasive).",
        "",
        "Team return by need: existence / relatedness / growth (Eqs. 1-3, weighted as in "
        "Eq. 6), both team robots summed; they add up to the team return ('-': scored before "
        "the split was kept; delete the run's contest.json to score it again).",
        "",
        "| run | match | layouts | success | team return | by need | "
        "UAV / UGV see the target | scripted success | scripted return | scripted by need |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r['label']} | {r['match']} | {r['layouts']} | {r['success']:.2f} | "
        f"{r['team_return']:.1f} | {_terms(r.get('terms'))} | {_sees(r)} | "
        f"{r['scripted_success']:.2f} | {r['scripted_return']:.1f} | "
        f"{_terms(r.get('scripted_terms'))} |"
        for r in results
    ]
    lines += summary_lines(results)
    labels = {(r["folder"], r["run"]): r["label"] for r in results}
    for run in runs:  # from config.yaml and the counters: a run record has no networks
        cfg = load_yaml(TrainConfig, Path(run) / "config.yaml")
        names = _names(run)
        lines.append(
            f"\n{labels.get((names['folder'], names['run']), names['run'])}: "
            f"{counters(run)['env_steps']:,} env-steps, scenario "
            f"{cfg.env.scenario}, seed {cfg.seed}, {world_kinds(cfg)}."
        )
    return "\n".join(lines)


def summary_lines(results: list[dict[str, Any]]) -> list[str]:
    """The tables over seeds of rows labelled by :func:`label_groups`: each group's mean
    scores and margins over the scripted team, then each later group minus the first."""
    cells: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for r in results:
        cells[r["group_label"], r["match"], r["layouts"]].append(r)
    lines = [
        "",
        "Over seeds: mean and 95% Student's t interval (scipy.stats.ttest_1samp). Minus "
        "scripted: each seed's score less the scripted team's on the same episodes (for the "
        "target's row: greedy_pursuit against the learned target less against evasive, so "
        "below zero is a target that evades more than evasive).",
        "",
        "| runs | seeds | match | layouts | success | team return | success minus scripted "
        "| return minus scripted |",
        "|---|---:|---|---|---:|---:|---:|---:|",
    ]
    for (group, match, world), rows in cells.items():
        success, ret = _column(rows, "success"), _column(rows, "team_return")
        lines.append(
            f"| {group} | {len(rows)} | {match} | {world} | "
            f"{mean_interval(success, bounds=RATE)} | {mean_interval(ret)} | "
            f"{mean_interval(_margin(rows, 'success'), bounds=(-1.0, 1.0))} | "
            f"{mean_interval(_margin(rows, 'return'))} |"
        )
    groups = list(dict.fromkeys(r["group_label"] for r in results))
    if len(groups) < 2:
        return lines
    lines += [
        "",
        f"Each group minus {groups[0]} (the first given): the difference of the means over "
        "seeds with Welch's 95% t interval and p value (scipy.stats.ttest_ind, equal_var="
        "False); no interval with one seed on either side. Raw scores, so the groups must "
        "share the match's world; on the target's row a lower score is a target that "
        "evades more.",
        "",
        "| runs | match | layouts | success | p | team return | p |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    unmatched = []
    for group in groups[1:]:
        for (g, match, world), rows in cells.items():
            first = cells.get((groups[0], match, world))
            if g != group:
                continue
            if not first:
                unmatched.append(f"{group}: {match}, {world}")
                continue
            diffs = []
            for key, bounds, digits in (("success", (-1.0, 1.0), 2), ("team_return", None, 1)):
                x, y = _column(rows, key), _column(first, key)
                p = welch_p(x, y)
                diffs += [
                    format_interval(t_interval(x, y, bounds=bounds), digits),
                    "-" if p != p else f"{p:.2f}",
                ]
            lines.append(f"| {group} | {match} | {world} | " + " | ".join(diffs) + " |")
    if unmatched:
        lines += ["", f"Not in {groups[0]}, so not compared: " + "; ".join(unmatched) + "."]
    return lines


def _column(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [r[key] for r in rows]


def _margin(rows: list[dict[str, Any]], key: str) -> list[float]:
    """Each row's ``success`` or ``return`` less the scripted team's on the same episodes."""
    own = "success" if key == "success" else "team_return"
    return [r[own] - r[f"scripted_{key}"] for r in rows]
