"""``needsrl reproduce fig4``: the paper's All-, Own-, Others- and None-Needs comparison.

One sweep (``OUT/runs``) trains every variant of the team's needs model
(``team_agent.needs_mode``; the target keeps its full model in every run) with the same
hyperparameters over the same seeds; then, from those runs:

- **4a** ``fig4a.png``: the team's return per episode against env-steps, mean and a 95%
  bootstrap band over seeds per variant, in the worlds against the learning target
  (``charts/team_return``) and against the scripted evader (``charts/team_return_sparring``).
- **4b** ``fig4b.png``: evaluation episode 0 of each variant's first seed against its own
  learned target: the UAV, UGV and target paths over the obstacles (squares: starts; discs:
  ends).
- **4c** ``fig4c.png``: success over ``episodes`` evaluation episodes of 100 steps per
  variant, every seed a point, the mean and its Student's t interval; against each run's
  own learned target and against the scripted ``evasive`` and ``flee``.
- **claims** ``claims.md`` / ``claims.json``: each claim of Fig. 4 with its statistic,
  interval and verdict (:mod:`needsrl.experiments.claims`), and ``fig4.json`` with every
  number behind the figures.
- **scores** ``scores.md``: per opponent of 4c, every variant's success and team return
  over seeds and All-Needs minus each other variant, with a multiple-comparison correction
  over them (:mod:`needsrl.experiments.fig4_scores`).
- **predictors** ``predictors.md``: each robot's needs prediction error beside the error of
  predicting the mean label (:mod:`needsrl.experiments.fig4_predictors`).

Everything resumes: the sweep skips finished runs, and each run's evaluations and 4b panel
are cached in ``RUN/fig4_eval.json`` and ``RUN/fig4b_frame.npz`` while the run (its final
counters) and the episode count stay the same. Those caches are what a run record keeps
(:mod:`needsrl.experiments.records`), so a sweep finished over several machines draws the
same figures; ``train=False`` (``--no-train``) draws a sweep part-way, from its finished runs.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from needsrl.configs import InputError, cached_json, json_text, write_atomic, write_text_atomic
from needsrl.experiments.claims import (
    claims_json,
    claims_markdown,
    fig4_claims,
    interval,
    sample_mean,
)
from needsrl.experiments.evaluate import evaluate_run
from needsrl.experiments.fig4_predictors import predictor_errors, predictors_markdown
from needsrl.experiments.fig4_scores import fig4_scores, scores_markdown
from needsrl.experiments.records import counters, has_network
from needsrl.experiments.stats import RATE, t_interval
from needsrl.experiments.sweep import SweepSpec, check_spec_file, plan, run_status, run_sweep
from needsrl.training.logger import read_metrics

VARIANTS = ("all", "own", "others", "none")
"""The team's needs models of Fig. 4 (``team_agent.needs_mode``)."""
GRID_FIELD = "team_agent.needs_mode"
CURVES = {
    "against the learning target": "charts/team_return",
    "against the scripted evader": "charts/team_return_sparring",
}
"""Fig. 4a's panels: the metric of each world kind."""
OPPONENTS = ("self", "evasive", "flee")
"""Fig. 4c's opponents: each run's own learned target, then scripted evaders."""
DEFAULT_ENV_STEPS = 2_000_000
"""Env-steps per run: where the default run's return against the scripted evader has
flattened (BENCHMARKS.md; the report says how flat All-Needs' curve ends)."""
QUICK = {
    "num_envs": 4,  # one of them a sparring world (the default fraction, 0.25)
    "rollout_steps": 40,
    "seq_len": 10,
    "minibatches": 2,
    "epochs": 1,
    "select_episodes": 2,
    "env.max_steps": 20,
    "env.n_obstacles": 9,
}
"""``--quick``: the same pipeline on a tiny world and budget (a test of the pipeline)."""
QUICK_ENV_STEPS = 4 * 40 * 2
"""``--quick``'s env-steps per run: two updates."""


def fig4_spec(
    env_steps: int,
    seeds: int,
    scenario: str = "paper",
    quick: bool = False,
    overrides: dict[str, Any] | None = None,
):
    """The sweep of Fig. 4: every variant x ``seeds`` seeds (0 to seeds - 1); ``overrides``
    (config fields, the same for every run) join its base, where the sweep checks them."""
    if not isinstance(seeds, int) or seeds < 2:
        raise InputError(f"--seeds: got {seeds!r}; allowed: an integer >= 2 (intervals need 2)")
    base: dict[str, Any] = {"total_env_steps": env_steps, "env.scenario": scenario}
    if quick:
        base.update(QUICK)
    for key, value in (overrides or {}).items():
        if key in base or key == GRID_FIELD:
            raise InputError(f"{key}: set by reproduce fig4 itself; allowed: other config fields")
        base[key] = value
    return SweepSpec(
        name="fig4", base=base, grid={GRID_FIELD: list(VARIANTS)}, seeds=tuple(range(seeds))
    )


def read_curves(
    run: Path, metrics: list[str], log: list[dict] | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``(env-steps, values)`` of each metric from a run's metrics log (``log``: the log's
    records, read already)."""
    points: dict[str, tuple[list, list]] = {m: ([], []) for m in metrics}
    for rec in read_metrics(run) if log is None else log:
        for m in metrics:
            if m in rec and np.isfinite(rec[m]):
                points[m][0].append(rec["global_step"])
                points[m][1].append(rec[m])
    for m, (steps, _) in points.items():
        if not steps:
            raise InputError(f"{run}: no {m!r} in its metrics log")
    return {
        m: (np.asarray(s, np.float64), np.asarray(v, np.float64)) for m, (s, v) in points.items()
    }


def _fingerprint(run: Path) -> dict[str, Any]:
    """What tells this run's training from another's of the same config: its final
    env-steps and wall time (a cache made for another run's networks is not reused)."""
    c = counters(run)
    return {"env_steps": int(c["env_steps"]), "elapsed": float(c["elapsed"])}


def _needs_network(run: Path, cache: Path, key: Any) -> None:
    """Refuse to compute ``cache`` again for a run record, which has no network to play."""
    if has_network(run):
        return
    try:
        saved = json.loads(cache.read_text())["key"] if cache.suffix == ".json" else None
    except (OSError, ValueError, KeyError, TypeError):
        saved = None
    made = f"was made for {saved}, asked: {key}" if saved else "is missing or unreadable"
    raise InputError(
        f"{run}: a run record (no checkpoint.pt), and its {cache.name} {made}; computing it "
        "again needs the run folder itself"
    )


def evaluations(run: Path, episodes: int) -> dict[str, dict[str, Any]]:
    """The run's team against every opponent of 4c (mean actions), cached in the run."""
    cache = run / "fig4_eval.json"
    key = {"episodes": episodes, "opponents": list(OPPONENTS), **_fingerprint(run)}

    def compute() -> dict[str, dict[str, Any]]:
        _needs_network(run, cache, key)
        results = {}
        for target in OPPONENTS:
            r = evaluate_run(run, episodes, target=target)
            results[target] = {k: r[k] for k in ("success_rate", "tracked_fraction", "team_return")}
        return results

    return cached_json(cache, key, compute, "results")


def seed_band(curves: list[tuple[np.ndarray, np.ndarray]], points: int = 40) -> tuple:
    """Mean and 95% bootstrap band over seeds on a common env-step grid (interpolated)."""
    end = min(s[-1] for s, _ in curves)
    grid = np.linspace(max(s[0] for s, _ in curves), end, points)
    ys = np.stack([np.interp(grid, s, _smooth(v)) for s, v in curves])
    bands = np.array([interval((ys[:, j],), sample_mean) for j in range(points)])  # [points, 3]
    mean, low, high = bands.T
    return grid, mean, low, high


def _smooth(values: np.ndarray, window: int = 10) -> np.ndarray:
    """A trailing moving average (same length), so single updates' noise does not draw."""
    c = np.cumsum(np.insert(values, 0, 0.0))
    end = np.arange(1, len(values) + 1)
    start = np.maximum(end - window, 0)
    return (c[end] - c[start]) / (end - start)


def plot_curves(curves: dict[str, dict[str, list]], path: Path) -> None:
    """Fig. 4a: a panel per world kind, a mean curve and band per variant."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4), layout="constrained")
    axes = fig.subplots(1, len(CURVES), squeeze=False)[0]
    for ax, (title, metric) in zip(axes, CURVES.items(), strict=True):
        for variant in VARIANTS:
            grid, mean, low, high = seed_band(curves[metric][variant])
            (line,) = ax.plot(grid, mean, label=f"{variant.capitalize()}-Needs")
            ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
        ax.set_title(f"team return per episode, {title}", fontsize=10)
        ax.set_xlabel("env-steps")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("team return (mean, 95% bootstrap band over seeds)")
    axes[0].legend()
    fig.savefig(path, dpi=100)


def plot_paths(frames: dict[str, np.ndarray], path: Path) -> None:
    """Fig. 4b: each variant's evaluation episode 0, one panel per variant."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2 * len(frames), 3.6), layout="constrained")
    axes = fig.subplots(1, len(frames), squeeze=False)[0]
    for ax, (variant, frame) in zip(axes, frames.items(), strict=True):
        ax.imshow(frame)
        ax.set_title(f"{variant.capitalize()}-Needs", fontsize=10)
        ax.axis("off")
    fig.suptitle("Evaluation episode 0 (UAV, UGV, target paths; squares: starts)")
    fig.savefig(path, dpi=100)


def plot_success(success: dict[str, dict[str, list[float]]], path: Path) -> None:
    """Fig. 4c: a panel per opponent; every seed a point, the mean and its interval."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4 * len(OPPONENTS), 3.6), layout="constrained")
    axes = fig.subplots(1, len(OPPONENTS), squeeze=False)[0]
    for ax, opponent in zip(axes, OPPONENTS, strict=True):
        for i, variant in enumerate(VARIANTS):
            values = success[opponent][variant]
            m, lo, hi = t_interval(values, bounds=RATE)
            ax.scatter(np.full(len(values), i) + np.linspace(-0.1, 0.1, len(values)), values, s=14)
            ax.errorbar(i + 0.25, m, yerr=[[m - lo], [hi - m]], fmt="o", color="black", capsize=3)
        ax.set_xticks(range(len(VARIANTS)), [v.capitalize() for v in VARIANTS])
        name = "its own learned target" if opponent == "self" else opponent
        ax.set_title(f"success against {name}", fontsize=10)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=100)


def paths_frame(run: Path, episode: int = 0) -> np.ndarray:
    """:func:`last_frame`, cached in ``RUN/fig4b_frame.npz`` while the run's env-steps and
    ``episode`` stay the same (so a run record keeps its panel of 4b)."""
    cache = run / "fig4b_frame.npz"
    key = json.dumps({"episode": episode, **_fingerprint(run)})
    try:
        with np.load(cache) as saved:
            if str(saved["key"]) == key:
                return saved["frame"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):  # missing, torn
        pass  # or foreign: drawn again
    _needs_network(run, cache, key)
    frame = last_frame(run, episode)
    write_atomic(cache, lambda f: np.savez_compressed(f, key=np.array(key), frame=frame))
    return frame


def last_frame(run: Path, episode: int = 0) -> np.ndarray:
    """Evaluation episode ``episode`` of the run's team against its own target, drawn at
    its last step (obstacles, every path, starts and ends)."""
    from needsrl.env.core import acting_robots
    from needsrl.env.vector import VectorTrackingEnv
    from needsrl.experiments.episodes import NetworkActor, play_episodes
    from needsrl.experiments.evaluate import EVAL_SEED, load_agents, load_run, opponent

    cfg, ckpt = load_run(run)
    scripted = opponent(cfg, "self")
    agents = load_agents(cfg, ckpt, acting_robots(cfg.env, scripted), run)
    env = VectorTrackingEnv(cfg.env, 1, target_policy=scripted, autoreset=False)
    frames: list[np.ndarray] = []

    def keep(env: VectorTrackingEnv, rewards: dict, infos: dict) -> None:
        if infos[env.possible_agents[0]]["step"][0] >= cfg.env.max_steps:
            frames.append(env.render_frame(0))

    try:
        play_episodes(env, 1, NetworkActor(agents), EVAL_SEED + episode, on_step=keep)
    finally:
        env.close()
    return frames[-1]


def run_fig4(
    out: str | Path,
    seeds: int = 5,
    env_steps: int = DEFAULT_ENV_STEPS,
    episodes: int = 100,
    scenario: str = "paper",
    workers: int | None = None,
    backend: str = "local",
    quick: bool = False,
    progress: bool = True,
    overrides: dict[str, Any] | None = None,
    train: bool = True,
) -> dict[str, Any]:
    """Train (or resume) the sweep in ``OUT/runs``, then write the figures and the claims
    into ``OUT``; returns the numbers of ``fig4.json``. ``overrides``: config fields for
    every run (e.g. ``{"target_agent.actor_mean": "linear"}``). ``train=False``: train
    nothing, and draw from the runs of the sweep that have finished (runs or records), at
    least one per variant: a report of a sweep part-way."""
    out = Path(out)
    spec = fig4_spec(env_steps, seeds, scenario, quick, overrides)
    if train:
        run_sweep(spec, out / "runs", workers=workers, backend=backend, progress=progress)
    else:
        check_spec_file(out / "runs", spec)
    runs: dict[str, list[Path]] = {v: [] for v in VARIANTS}
    unfinished = []
    for r in plan(spec):
        if run_status(out / "runs" / r.name, r.config)[1]:
            runs[r.values[GRID_FIELD]].append(out / "runs" / r.name)
        else:
            unfinished.append(r.name)
    if train and unfinished:  # another process trains them: the figures wait for it
        raise InputError(
            f"{out / 'runs'}: {', '.join(unfinished)} not finished (another sweep or trainer "
            "has them); run this again when they are, or draw the rest with --no-train"
        )
    # Every finished run's evaluations and each variant's 4b panel are cached first, so
    # that a report part-way leaves them in the runs (and their records) even where it
    # cannot draw the figures yet.
    evals = {v: [evaluations(run, episodes) for run in rs] for v, rs in runs.items()}
    # every finished run's frame: whichever run is a variant's first when the sweep is whole
    frames = {v: [paths_frame(run) for run in rs][0] for v, rs in runs.items() if rs}
    if missing := [v for v, rs in runs.items() if not rs]:
        raise InputError(
            f"{out / 'runs'}: no finished run of {', '.join(missing)} (the finished runs' "
            "evaluations are cached); allowed with --no-train: a sweep with at least one "
            "finished run of every variant"
        )
    logs = {run: read_metrics(run) for rs in runs.values() for run in rs}
    read = {run: read_curves(run, list(CURVES.values()), log) for run, log in logs.items()}
    curves = {
        metric: {v: [read[run][metric] for run in rs] for v, rs in runs.items()}
        for metric in CURVES.values()
    }
    success = {
        o: {v: [e[o]["success_rate"] for e in evals[v]] for v in VARIANTS} for o in OPPONENTS
    }
    claims = fig4_claims(curves[CURVES["against the learning target"]], success["self"])
    plot_curves(curves, out / "fig4a.png")
    plot_paths(frames, out / "fig4b.png")
    plot_success(success, out / "fig4c.png")
    all_curve = curves[CURVES["against the learning target"]]["all"]
    scores = fig4_scores(evals, OPPONENTS)
    predictors = predictor_errors({v: [logs[run] for run in rs] for v, rs in runs.items()})
    result = {
        "seeds": seeds,
        "runs": {v: [run.name for run in rs] for v, rs in runs.items()},
        "env_steps": env_steps,
        "episodes": episodes,
        "scenario": scenario,
        "quick": quick,
        "flattening": flattening(all_curve),
        "evaluations": evals,
        "claims": claims_json(claims),
        "scores": scores,
        "predictors": predictors,
    }
    write_text_atomic(out / "fig4.json", json_text(result))
    write_text_atomic(out / "claims.json", json_text(claims_json(claims)))
    write_text_atomic(out / "claims.md", claims_markdown(claims) + "\n")
    write_text_atomic(out / "scores.md", scores_markdown(scores))
    write_text_atomic(out / "predictors.md", predictors_markdown(predictors))
    return result


def flattening(curves: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """How flat a variant's mean curve ends: its rise over the last quarter of the budget
    as a fraction of its whole rise (near 0: flattened)."""
    grid, mean, _, _ = seed_band(curves, points=41)
    rise = mean[-1] - mean[0]
    last_quarter = mean[-1] - mean[30]
    return {
        "whole_rise": float(rise),
        "last_quarter_rise": float(last_quarter),
        "last_quarter_fraction": float(last_quarter / rise) if rise else float("nan"),
    }
