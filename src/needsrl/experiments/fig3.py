"""Fig. 3: the team's trajectories with one need-share input fixed on a grid over the simplex.

From trained All-Needs runs, an evaluation-time intervention (:class:`FixedNeeds`) puts a
constant (E, R, G) vector in place of one of the team's needs inputs while the true needs
keep changing: **3a** (``fix_others``) the aligned prediction of the target's needs, **3b**
(``fix_own``) each team robot's own shares.

**The grid** (:class:`Fig3Grid`), as in the paper ("one ERG need proportion constant while
varying the proportions of the other two"): row ``i`` holds need ``grid.rows[i]`` (E, R, G)
at ``grid.held`` (0.1); column ``j`` gives the first of the other two needs (E, R, G order)
``grid.firsts[j]`` (0.1, 0.2, 0.5, 0.8) and the second the rest, ``1 - held - first``. The
default holds every sub-figure the paper names: R = 0.1, E = 0.5, G = 0.4 (3a); E = 0.1,
R = 0.8, G = 0.1 and E = 0.1, R = 0.2, G = 0.7 (3b). Top-left in each image: the
un-intervened reference. A vector in two rows (a corner such as 0.8, 0.1, 0.1) is played once.

Every cell plays ``episodes`` evaluation episodes per run, as ``needsrl evaluate`` does
(seeds from ``EVAL_SEED``, mean actions). Its two numbers, means over all runs' episodes:
the **path distance** (m) between each robot's positions with and without the intervention
at the same step of the same episode, over steps and robots (:func:`mean_path_distance`),
and the **tracked fraction**. Its picture: the first run's evaluation episode 0, the very
episode measured, at its last step (obstacles, paths, start squares, end discs).

Written into ``out``: ``fig3a.png``, ``fig3b.png``, ``fig3.json`` (every cell's numbers,
also per run; the grid; the runs) and ``fig3.md`` (the tables; with several runs, 95%
Student's t intervals over the runs' means).
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from needsrl.agents.networks import FixedNeeds
from needsrl.configs import InputError, json_text, load_yaml, write_text_atomic
from needsrl.env.core import acting_robots
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import NetworkActor
from needsrl.experiments.evaluate import EVAL_SEED, load_agents, load_run, opponent, parse_shares
from needsrl.experiments.stats import BOUNDS, mean_interval
from needsrl.experiments.trajectories import mean_path_distance, play_paths
from needsrl.training.config import TrainConfig
from needsrl.world.config import TEAM

NEEDS = ("E", "R", "G")
PANELS = {"3a": "fix_others", "3b": "fix_own"}
"""Each panel's intervention (the :class:`FixedNeeds` field it sets)."""
TITLES = {
    "3a": "Fixed predicted others' needs (the team's aligned prediction of the target's)",
    "3b": "Fixed own needs (each team robot's own shares)",
}
MODES = ("all",)
"""Team needs modes a run may have: both inputs must be live for fixing either to mean
anything (Own-Needs never reads the prediction, Others-Needs not its own shares)."""
NUM_ENVS = 25
"""Worlds per batch, as ``evaluate_run``'s default (the results do not depend on it)."""
METRICS = ("path_distance", "tracked_fraction", "success_rate", "team_return")
"""What each cell records per run."""


@dataclass(frozen=True)
class Fig3Grid:
    """The share vectors of one panel: one row per need held fixed, one column per split."""

    held: float = 0.1
    """The share of the need held fixed in every row."""
    firsts: tuple[float, ...] = (0.1, 0.2, 0.5, 0.8)
    """Columns: the share of the first of the other two needs (E, R, G order); the second
    gets ``1 - held - first``."""
    rows: tuple[str, ...] = NEEDS
    """The needs held fixed, one row each, from E, R, G."""

    def __post_init__(self) -> None:
        def number(x: Any) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

        if not (number(self.held) and 0 <= self.held < 1):
            raise InputError(f"grid.held: got {self.held!r}; allowed: a share in [0, 1)")
        firsts, rows = self.firsts, self.rows
        ok = isinstance(firsts, (tuple, list)) and len(firsts) > 0
        ok = ok and all(number(x) and 0 <= x <= 1 - self.held + 1e-9 for x in firsts)
        if not ok or len(set(firsts)) != len(firsts):
            raise InputError(
                f"grid.firsts: got {firsts!r}; allowed: distinct shares in "
                f"[0, 1 - held = {1 - self.held:g}], at least one"
            )
        ok = isinstance(rows, (tuple, list)) and len(rows) > 0 and len(set(rows)) == len(rows)
        if not ok or not set(rows) <= set(NEEDS):
            raise InputError(f"grid.rows: got {rows!r}; allowed: distinct needs of {NEEDS}")
        object.__setattr__(self, "firsts", tuple(float(x) for x in firsts))
        object.__setattr__(self, "rows", tuple(rows))

    def cells(self) -> list[tuple[str, list[float]]]:
        """Row by row, each cell's held need and its (E, R, G) vector."""
        out = []
        for held in self.rows:
            i = NEEDS.index(held)
            j, k = (n for n in range(3) if n != i)
            for first in self.firsts:
                v = [0.0, 0.0, 0.0]
                v[i], v[j] = float(self.held), first
                v[k] = max(0.0, 1.0 - self.held - first)  # rounding may leave -1e-17
                out.append((held, v))
        return out

    def describe(self) -> str:
        """The layout in words, for the JSON and the markdown."""
        return (
            f"rows: {', '.join(self.rows)} held at {self.held:g}; columns: the first other "
            f"need (E, R, G order) at {', '.join(f'{x:g}' for x in self.firsts)}, the "
            "second at the rest"
        )


FIG3_GRID = Fig3Grid()
"""The default grid: 3 rows x 4 columns per panel."""
QUICK_GRID = Fig3Grid(firsts=(0.2, 0.7))
"""``quick``: 3 rows x 2 columns, and at most 2 episodes per cell."""


def all_needs_runs(folder: str | Path) -> list[Path]:
    """A sweep folder's run folders whose team is All-Needs, sorted by name; a run not yet
    finished is refused by name (the panels would mix budgets)."""
    from needsrl.experiments.crossplay import sweep_runs
    from needsrl.experiments.sweep import run_status

    runs, unfinished = [], []
    for r in sweep_runs(folder):
        cfg = load_yaml(TrainConfig, r / "config.yaml")
        if cfg.team_agent.needs_mode in MODES:
            (runs if run_status(r, cfg)[1] else unfinished).append(r)
    if unfinished:
        raise InputError(
            f"--sweep: {', '.join(r.name for r in unfinished)} not finished; allowed: a sweep "
            "whose All-Needs runs have finished (or choose runs with --runs)"
        )
    if not runs:
        raise InputError(f"runs: {folder} holds no All-Needs runs (team_agent.needs_mode all)")
    return runs


def _check_run(run: Path, checkpoint: str) -> tuple[TrainConfig, dict]:
    if not Path(run).is_dir():
        raise InputError(f"runs: {run} does not exist; allowed: trained run folders")
    cfg, ckpt = load_run(run, checkpoint)
    mode = cfg.team_agent.needs_mode
    if mode not in MODES:
        raise InputError(
            f"runs: {run} has team_agent.needs_mode {mode!r}; allowed: {MODES} (All-Needs, "
            "whose team reads both its own shares, fixed in 3b, and the aligned prediction "
            "of the target's, fixed in 3a)"
        )
    return cfg, ckpt


class _FirstLastFrame:
    """A step hook keeping world 0's frame at the first batch's last step, when ``on``:
    evaluation episode 0 itself, drawn before the next batch resets it."""

    def __init__(self, on: bool) -> None:
        self.on = on
        self.frames: list[np.ndarray] = []

    def __call__(self, env: VectorTrackingEnv, rewards: dict, infos: dict) -> None:
        last = infos[env.possible_agents[0]]["step"][0] >= env.config.max_steps
        if self.on and last and not self.frames:
            self.frames.append(env.render_frame(0))


def _fixed(panel: str | None, shares: list[float] | None) -> FixedNeeds:
    if panel is None or shares is None:
        return FixedNeeds()
    field = PANELS[panel]  # "fix_own" -> FixedNeeds.own
    return FixedNeeds(**{field.removeprefix("fix_"): parse_shares(field, shares)})


Cell = tuple[str | None, str | None, list[float] | None]
"""A cell: its panel, the need held and the fixed shares (all None: the reference)."""


def _play_run(
    run: Path,
    cfg: TrainConfig,
    ckpt: dict,
    scripted: str | None,
    cells: list[Cell],
    episodes: int,
    draw: bool,
    bar: tqdm,
) -> tuple[list[dict[str, float]], list[np.ndarray]]:
    """Every cell's numbers in one run (cell 0, the reference, first), and with ``draw``
    every cell's picture of episode 0."""
    # One load per run: building the networks (orthogonal init) costs more than a cell's
    # episodes; each cell then only swaps the team's intervention.
    agents = load_agents(cfg, ckpt, acting_robots(cfg.env, scripted), run)
    env = VectorTrackingEnv(
        cfg.env, min(NUM_ENVS, episodes), target_policy=scripted, autoreset=False
    )
    numbers, frames, reference = [], [], None
    played: dict[tuple, tuple[dict[str, float], list[np.ndarray]]] = {}
    try:
        for panel, _, shares in cells:
            # A corner such as (0.8, 0.1, 0.1) lies in two rows; its episodes are the same.
            key = (panel, None if shares is None else tuple(shares))
            if key not in played:
                fixed = _fixed(panel, shares)
                agents.fixed = {a: fixed for a in TEAM}  # what load_agents(..., fixed) sets
                hook = _FirstLastFrame(draw)
                log, paths = play_paths(env, episodes, NetworkActor(agents), EVAL_SEED, hook)
                reference = paths if reference is None else reference
                summary = log.summary()
                distance = float(mean_path_distance(paths, reference).mean())
                metrics = {m: summary[m] for m in METRICS[1:]}
                played[key] = ({"path_distance": distance, **metrics}, hook.frames)
            numbers.append(played[key][0])
            frames += played[key][1]
            bar.update()
    finally:
        env.close()
    return numbers, frames


def run_fig3(
    runs: list[Path],
    out: Path,
    episodes: int = 20,
    grid: Fig3Grid | None = None,
    quick: bool = False,
    progress: bool = True,
    target: str = "self",
    checkpoint: str = "last",
) -> dict[str, Any]:
    """Both panels from ``runs`` (All-Needs run folders) into ``out``; returns fig3.json's
    content. ``target``: ``self`` (each run's own target) or a scripted policy name.
    ``quick``: :data:`QUICK_GRID` (unless ``grid`` is given) and at most 2 episodes."""
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InputError(f"episodes: got {episodes!r}; allowed: an integer >= 1")
    if grid is not None and not isinstance(grid, Fig3Grid):
        raise InputError(f"grid: got {grid!r}; allowed: a Fig3Grid")
    grid = grid or (QUICK_GRID if quick else FIG3_GRID)
    episodes = min(episodes, 2) if quick else episodes
    runs = [Path(r) for r in runs]
    if not runs:
        raise InputError("runs: none given; allowed: one or more All-Needs run folders")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"out: {out} is a file; allowed: a folder (created if missing)")
    # Refuse every bad run before minutes of evaluation are spent on the good ones.
    loaded = [_check_run(r, checkpoint) for r in runs]
    scripted = [opponent(cfg, target) for cfg, _ in loaded]
    cells: list[Cell] = [(None, None, None), *((p, h, s) for p in PANELS for h, s in grid.cells())]
    per_run: list[list[dict[str, float]]] = []
    frames: list[np.ndarray] = []
    bar = tqdm(total=len(runs) * len(cells), desc="fig3 cells", disable=not progress)
    try:
        for r, (run, (cfg, ckpt)) in enumerate(zip(runs, loaded, strict=True)):
            numbers, drawn = _play_run(run, cfg, ckpt, scripted[r], cells, episodes, r == 0, bar)
            per_run.append(numbers)
            frames += drawn  # run 0 alone draws
    finally:
        bar.close()

    def cell(c: int) -> dict[str, Any]:
        _, held, shares = cells[c]
        values = {m: [numbers[c][m] for numbers in per_run] for m in METRICS}
        return {
            "held": held,
            "shares": None if shares is None else [round(x, 6) for x in shares],
            **{m: float(np.mean(v)) for m, v in values.items()},
            "per_run": values,
        }

    result: dict[str, Any] = {
        "runs": [str(r) for r in runs],
        "episodes": episodes,
        "seed": EVAL_SEED,
        "target": target,
        "checkpoint": checkpoint,
        "grid": {"held": grid.held, "firsts": list(grid.firsts), "rows": list(grid.rows)},
        "layout": grid.describe(),
        "picture": {"run": str(runs[0]), "episode": 0},
        "reference": cell(0),
        "panels": {
            p: {
                "intervention": PANELS[p],
                "title": TITLES[p],
                "cells": [cell(c) for c in range(len(cells)) if cells[c][0] == p],
            }
            for p in PANELS
        },
    }
    out.mkdir(parents=True, exist_ok=True)
    for p in PANELS:
        mine = [frames[c] for c in range(len(cells)) if cells[c][0] == p]
        _plot(result, p, len(grid.rows), frames[0], mine, out / f"fig{p}.png")
    write_text_atomic(out / "fig3.json", json_text(result) + "\n")
    write_text_atomic(out / "fig3.md", fig3_markdown(result))
    return result


def _plot(
    result: dict[str, Any],
    panel: str,
    rows: int,
    reference: np.ndarray,
    frames: list[np.ndarray],
    path: Path,
) -> None:
    """One panel's image: the reference top-left, then a row per held need."""
    from matplotlib.figure import Figure  # no pyplot: no global figure state

    cells = result["panels"][panel]["cells"]
    cols = len(cells) // rows + 1
    fig = Figure(figsize=(2.8 * cols, 3.0 * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for i, j in np.ndindex(rows, cols):
        ax, k = axes[i, j], i * (cols - 1) + j - 1
        ax.set_xticks([])
        ax.set_yticks([])
        if j == 0 and i > 0:
            ax.axis("off")
            continue
        c = result["reference"] if j == 0 else cells[k]
        ax.imshow(reference if j == 0 else frames[k])
        title = "E R G: " + ", ".join(f"{x:g}" for x in c["shares"]) if j else "reference"
        ax.set_title(title, fontsize=8)
        ax.set_xlabel(f"Δ {c['path_distance']:.2f} m · tracked {c['tracked_fraction']:.2f}")
        if j == 1:
            ax.set_ylabel(f"{c['held']} held at {result['grid']['held']:g}")
    fig.suptitle(
        textwrap.fill(
            f"Fig. {panel}: {TITLES[panel]}. Pictures: evaluation episode 0 of "
            f"{Path(result['picture']['run']).name}. Δ: mean distance (m) from the reference "
            f"paths at the same step; tracked: tracked fraction; means over "
            f"{result['episodes']} episodes x {len(result['runs'])} run(s).",
            width=int(30 * cols),
        ),
        fontsize=9,
    )
    fig.savefig(path, dpi=100)


def fig3_markdown(result: dict[str, Any]) -> str:
    """fig3.json as markdown tables, one per panel (reference row first)."""
    n, e = len(result["runs"]), result["episodes"]
    spread = " [95% t interval over the runs' means]" if n > 1 else ""
    lines = [
        f"# Fig. 3: fixed need shares ({n} run(s), {e} evaluation episodes each from seed "
        f"{result['seed']:,}, mean actions, target: {result['target']})",
        "",
        f"Runs: {', '.join(result['runs'])}. Grid: {result['layout']}. Path distance: the "
        "mean distance (m) between positions at the same step in the same episode with and "
        f"without the intervention, over steps and robots. Each number: the mean{spread}.",
    ]
    for p, panel in result["panels"].items():
        lines += [
            "",
            f"## Fig. {p}: {panel['title']} (`{panel['intervention']}`)",
            "",
            "| held | E | R | G | path distance (m) | tracked fraction | success |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        for c in [result["reference"], *panel["cells"]]:
            shares = [f"{x:g}" for x in c["shares"]] if c["shares"] else ["-"] * 3
            nums = [mean_interval(c["per_run"][m], bounds=BOUNDS.get(m)) for m in METRICS[:3]]
            lines.append(f"| {c['held'] or 'reference'} | {' | '.join(shares + nums)} |")
    return "\n".join(lines) + "\n"


__all__ = ["FIG3_GRID", "QUICK_GRID", "Fig3Grid", "all_needs_runs", "fig3_markdown", "run_fig3"]
