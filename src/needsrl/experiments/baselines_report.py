"""The report of ``needsrl reproduce baselines``: ``baselines.md``, ``baselines.json`` and
``curves.png`` from the runs' evaluations and learning curves (see
:mod:`needsrl.experiments.baselines` for the comparison's rules), and ``progress.md``, the
finished runs' scores while some are still missing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from needsrl.configs import json_text, write_text_atomic
from needsrl.experiments.baselines import METHODS
from needsrl.experiments.baselines_scores import TARGETS, TEAM
from needsrl.experiments.claims import final_return
from needsrl.experiments.evaluate import EVAL_SEED
from needsrl.experiments.fig4 import seed_band
from needsrl.experiments.stats import BOUNDS, t_interval

LABELS = {
    "needsrl": "needsrl (needs-guided independent PPO)",
    "ippo": "BenchMARL IPPO",
    "mappo": "BenchMARL MAPPO",
}
METRICS = ("success_rate", "tracked_fraction", "team_return")
PROGRESS_FILE = "progress.md"
Curve = tuple[np.ndarray, np.ndarray]


def _stat(values: list[float], bounds: tuple[float, float] | None = None) -> dict[str, Any]:
    mean, low, high = t_interval(values, bounds=bounds)
    return {"mean": mean, "low": low, "high": high, "seeds": values}


def summarize(runs: dict[str, list[dict]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per evaluation (each scripted target, then the scripted team), per method, per
    metric: the mean over seeds, its 95% Student's t interval and every seed's value."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for name in (*TARGETS, TEAM):
        metrics = (*METRICS, "target_return") if name == TEAM else METRICS
        out[name] = {
            m: {
                k: _stat([r["evaluations"][name][k] for r in runs[m]], BOUNDS.get(k))
                for k in metrics
            }
            for m in METHODS
        }
    return out


def _fmt(s: dict[str, Any], digits: int = 2) -> str:
    return f"{s['mean']:.{digits}f} [{s['low']:.{digits}f}, {s['high']:.{digits}f}]"


def _seeds(s: dict[str, Any], digits: int = 2) -> str:
    return ", ".join(f"{v:.{digits}f}" for v in s["seeds"])


def verdict(stats: dict[str, dict[str, Any]], higher: bool = True) -> str:
    """Which method has the best mean (``higher`` or lower), and whether the intervals of
    the best clear each other method's."""
    order = sorted(METHODS, key=lambda m: stats[m]["mean"], reverse=higher)
    top = [m for m in order if stats[m]["mean"] == stats[order[0]]["mean"]]
    if len(top) == len(order):
        return f"every method has the same mean ({stats[top[0]]['mean']:.2f})."
    parts = []
    for other in order[len(top) :]:
        b = stats[other]
        apart = all(
            stats[t]["low"] > b["high"] if higher else stats[t]["high"] < b["low"] for t in top
        )
        how = "the intervals do not overlap" if apart else "the intervals overlap"
        parts.append(f"{'ahead of' if apart else 'not separated from'} {LABELS[other]} ({how})")
    best = " and ".join(f"**{LABELS[m]}**" for m in top) + (" (tied)" if len(top) > 1 else "")
    return f"best mean: {best}, " + "; ".join(parts) + "."


def _recipe(setting: dict[str, Any]) -> str:
    """BenchMARL's batch and optimiser settings of this comparison, in words."""
    b = setting["benchmarl"]
    frames, envs, exp = b["frames_per_batch"], b["n_envs"], b["experiment"]
    size = exp["on_policy_minibatch_size"]
    return (
        f"{frames:,} env-steps per update ({envs} worlds x {frames // envs} steps), "
        f"{exp['on_policy_n_minibatch_iters']} epoch(s) of {-(-frames // size)} minibatches, "
        f"gamma {exp['gamma']}, GAE lambda {b['algorithm_overrides']['lmbda']}, learning rate "
        f"{exp['lr']:g}"
    )


def markdown(setting: dict[str, Any], summary: dict, final: dict, runs: dict) -> str:
    """``baselines.md``: the setting, the held-out scores, the curves' ends, the run times."""
    seeds = ", ".join(map(str, setting["seeds"]))
    lines = [
        "# needsrl against BenchMARL's IPPO and MAPPO",
        "",
        f"{setting['env_steps']:,} env-steps per run, seeds {seeds}"
        f"{' (--quick: a tiny world and budget, a test of the pipeline)' if setting['quick'] else ''}. "
        "The paper's setting for every method: every robot learns, the target too, and no "
        "scripted opponent trains anyone (needsrl: the default TrainConfig with "
        "sparring_fraction=0; BenchMARL: one group per robot, its default MLP on flattened "
        "maps). Each library's own recipe on the same world, budget and discount (needsrl: "
        "its defaults; BenchMARL: "
        + (
            "under --quick, needsrl's batch shape scaled to the tiny budget"
            if setting["quick"]
            else "its on-policy defaults, with needsrl's discount"
        )
        + f": {_recipe(setting)}); no method tuned.",
        "",
        f"Scores: each run's final networks (no checkpoint selection, for any method), "
        f"{setting['episodes']} episodes per opponent on needsrl's evaluation worlds "
        f"(seeds from {EVAL_SEED:,}), mean actions, against opponents none of them trained "
        "against. Per method: mean over seeds [95% Student's t interval], then every seed.",
        "",
        "## The team against scripted targets",
    ]
    for name in TARGETS:
        lines += [
            "",
            f"### {name}",
            "",
            "| method | success rate | tracked fraction | team return | success per seed |",
            "|---|---:|---:|---:|---|",
        ]
        lines += _method_rows(summary[name], "team_return")
        lines += ["", "Success: " + verdict({m: summary[name][m]["success_rate"] for m in METHODS})]
    lines += [
        "",
        f"## The learned target against the scripted {TEAM} team",
        "",
        "The team's success against each run's learned target: lower means the target evades "
        "better.",
        "",
        "| method | team's success rate | tracked fraction | target return | success per seed |",
        "|---|---:|---:|---:|---|",
    ]
    lines += _method_rows(summary[TEAM], "target_return")
    stats = {m: summary[TEAM][m]["success_rate"] for m in METHODS}
    lines += ["", "Evasion (the team's success, lower is better): " + verdict(stats, False)]
    lines += [
        "",
        "## Learning curves",
        "",
        "`curves.png`: the team's return per episode (UAV + UGV) against env-steps during "
        "training, mean and 95% band over seeds. Each method trains against its own learning "
        "target, and those differ between methods: the curves show learning, the held-out "
        "scores above compare. The last 10% of each curve (team return):",
        "",
        "| method | final team return in training | per seed | env-steps per run | "
        "minutes per run |",
        "|---|---:|---|---:|---:|",
    ]
    for m in METHODS:
        steps = sorted({r["env_steps"] for r in runs[m]})
        minutes = np.mean([r["train_minutes"] for r in runs[m]])
        lines.append(
            f"| {LABELS[m]} | {_fmt(final[m], 1)} | {_seeds(final[m], 1)} | "
            f"{', '.join(f'{s:,}' for s in steps)} | {minutes:.1f} |"
        )
    lines += [
        "",
        "Env-steps: as trained (each library ends the batch that crosses the budget). "
        "Minutes: wall time of training on the machine that ran it (runs side by side on its "
        "cores, one torch thread each).",
    ]
    return "\n".join(lines) + "\n"


def plot(curves: dict[str, list[Curve]], path: Path) -> dict[str, dict[str, list[float]]]:
    """``curves.png``: one curve and band per method; returns the plotted numbers."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.2), layout="constrained")
    ax = fig.subplots()
    drawn = {}
    for m in METHODS:
        grid, mean, low, high = seed_band(curves[m])
        (line,) = ax.plot(grid, mean, label=LABELS[m])
        ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
        drawn[m] = {
            k: v.tolist()
            for k, v in zip(
                ("env_steps", "mean", "low", "high"), (grid, mean, low, high), strict=True
            )
        }
    ax.set_xlabel("env-steps")
    ax.set_ylabel("team return per episode (mean, 95% band)")
    ax.set_title(
        "team return in training, each method against its own learning target", fontsize=10
    )
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=100)
    return drawn


def write_report(
    out: Path,
    setting: dict[str, Any],
    runs: dict[str, list[dict]],
    names: dict[str, list[str]],
    curves: dict[str, list[Curve]],
) -> dict[str, Any]:
    """Write ``baselines.md``, ``baselines.json`` and ``curves.png`` into ``out``."""
    summary = summarize(runs)
    final = {m: _stat([final_return(v) for _, v in curves[m]]) for m in METHODS}
    drawn = plot(curves, out / "curves.png")
    result = {
        "setting": setting,
        "summary": summary,
        "final_training_return": final,
        "runs": {
            m: [{"run": n, **r} for n, r in zip(names[m], runs[m], strict=True)] for m in METHODS
        },
        "curves": drawn,
    }
    write_text_atomic(out / "baselines.json", json_text(result))
    write_text_atomic(out / "baselines.md", markdown(setting, summary, final, runs))
    (out / PROGRESS_FILE).unlink(missing_ok=True)  # superseded by the report
    return result


def write_progress(
    out: Path, runs: dict[str, dict], curves: dict[str, Curve], missing: list[str]
) -> None:
    """``progress.md``: every finished run's scores and the end of its learning curve, a
    row a run (``runs`` and ``curves`` keyed by run name, ``METHOD-sSEED``), and the runs
    the report still waits for. No means or intervals: those wait for every seed."""
    head = " | ".join(f"vs {t}" for t in TARGETS)
    lines = [
        "# needsrl against BenchMARL's IPPO and MAPPO: the runs finished so far",
        "",
        f"{len(runs)} of {len(runs) + len(missing)} runs finished; the report "
        f"(`baselines.md`, means and intervals over seeds) waits for {', '.join(missing)}.",
        "",
        "Each run's final networks, mean actions, on needsrl's evaluation worlds (seeds from "
        f"{EVAL_SEED:,}). Team: success / team return against each scripted target. Target: "
        f"the {TEAM} team's success / the target's return against it (lower success: the "
        "target evades better). Training: the mean team return of the last 10% of its "
        "learning curve, against its own learning target.",
        "",
        f"| run | env-steps | minutes | {head} | target vs {TEAM} | training |",
        "|---|---:|---:|" + "---:|" * (len(TARGETS) + 2),
    ]
    for name, record in runs.items():
        ev = record["evaluations"]
        team = " | ".join(
            f"{ev[t]['success_rate']:.2f} / {ev[t]['team_return']:.1f}" for t in TARGETS
        )
        lines.append(
            f"| {name} | {record['env_steps']:,} | {record['train_minutes']:.0f} | {team} | "
            f"{ev[TEAM]['success_rate']:.2f} / {ev[TEAM]['target_return']:.1f} | "
            f"{final_return(curves[name][1]):.1f} |"
        )
    write_text_atomic(out / PROGRESS_FILE, "\n".join(lines) + "\n")


def _method_rows(cells: dict[str, dict[str, Any]], returns: str) -> list[str]:
    """One table row per method: success, tracked fraction, the ``returns`` column, seeds."""
    rows = []
    for m in METHODS:
        c = cells[m]
        rows.append(
            f"| {LABELS[m]} | {_fmt(c['success_rate'])} | {_fmt(c['tracked_fraction'])} | "
            f"{_fmt(c[returns], 1)} | {_seeds(c['success_rate'])} |"
        )
    return rows
