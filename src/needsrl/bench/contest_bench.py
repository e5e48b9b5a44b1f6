"""``needsrl bench contest``: trained runs scored on what they never trained on.

For each run: its team (last checkpoint, mean actions) against every scripted target, on
the run's own layout distribution and on unseen layout families (:data:`LAYOUT_FAMILIES`);
its trained target against the scripted ``greedy_pursuit`` team (how much it evades). The
scripted team's scores on the same episodes stand beside them as the yardstick. All
episodes use the evaluation seeds (``EVAL_SEED`` on): no run trained or was selected on
them, and best.pt is not used (it is selected against ``select_target``, one of the targets
here), so every number is of the last networks.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from needsrl.bench.env_bench import machine
from needsrl.configs import apply_overrides
from needsrl.experiments.evaluate import evaluate_run, evaluate_scripted, load_run
from needsrl.policies import TARGET_POLICIES

LAYOUT_FAMILIES: dict[str, dict[str, Any]] = {
    "dense": {"n_obstacles": 28},
    "large": {"arena_size": 60.0, "n_obstacles": 36},
    "tall, big blocks": {"tall_fraction": 0.9, "obstacle_side": (2.5, 4.0)},
}
"""Unseen layout families (overrides of the run's world): 75% more obstacles in the same
arena; a 60 m arena at the same obstacle density; nearly every block tall and larger."""


def _cells(r: dict[str, Any]) -> str:
    return f"{r['success_rate']:.2f} | {r['team_return']:.1f}"


def contest_rows(run: Path, episodes: int) -> list[str]:
    """Markdown rows of one run: team vs each target and layout family, target vs greedy."""
    cfg, _ = load_run(run)
    rows = []
    worlds = {"training layouts": {}} | LAYOUT_FAMILIES
    for world, overrides in worlds.items():
        for target in TARGET_POLICIES:
            if world != "training layouts" and target != "evasive":
                continue  # the unseen families: against evasive only (the slowest to run)
            learned = evaluate_run(run, episodes, target, env_overrides=overrides)
            env = apply_overrides(cfg.env, overrides) if overrides else cfg.env
            scripted = evaluate_scripted("greedy_pursuit", target, episodes, env)
            rows.append(
                f"| {run.name} | team vs {target} | {world} | {_cells(learned)} | "
                f"{_cells(scripted)} |"
            )
    if cfg.target in ("learn", "frozen"):
        target = evaluate_run(run, episodes, team="greedy_pursuit")
        evasive = evaluate_scripted("greedy_pursuit", "evasive", episodes, cfg.env)
        rows.append(
            f"| {run.name} | greedy_pursuit team vs its target | training layouts | "
            f"{_cells(target)} | {_cells(evasive)} (vs evasive) |"
        )
    return rows


def run_contest_bench(runs: list[Path], episodes: int = 100) -> str:
    """The table of :func:`contest_rows` for every run, with the machine and the budget."""
    lines = [
        f"Machine: {machine()}",
        "",
        f"{episodes} evaluation episodes per cell (seeds from 1,000,000), mean actions, last "
        "checkpoint. Scripted: the greedy_pursuit team on the same episodes.",
        "",
        "| run | match | layouts | success | team return | scripted success | scripted return |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for run in runs:
        cfg, ckpt = load_run(run)
        lines += contest_rows(run, episodes)
        lines.append(
            f"| {run.name} | ({ckpt['counters']['env_steps']:,} env-steps, scenario "
            f"{getattr(cfg.env, 'scenario', 'paper')}, seed {cfg.seed}) | | | | | |"
        )
    return "\n".join(lines)
