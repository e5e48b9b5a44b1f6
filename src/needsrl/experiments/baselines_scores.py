"""The baselines comparison's scores: each run's final team against the scripted targets
and its learned target against the scripted team, on needsrl's evaluation worlds, cached in
the run's folder while the run and the episode count stay the same (``baselines`` module
doc, "Scores on opponents none of them trained against")."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from needsrl.configs import InputError, cached_json
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import JointActor, ScriptedTeam, play_episodes
from needsrl.experiments.evaluate import EVAL_SEED, evaluate_run
from needsrl.experiments.records import counters as run_counters
from needsrl.experiments.records import has_network
from needsrl.world.config import TARGET

TARGETS = ("evasive", "to_destination", "random_walk", "hide")
"""The scripted targets each run's team meets (none trained against them)."""
TEAM = "greedy_pursuit"
"""The scripted team each run's learned target meets."""
EVAL_ENVS = 25
"""Worlds per evaluation batch (``evaluate_run``'s default)."""
EVAL_FILE = "baselines_eval.json"
POLICY_FILE = "policies.pt"
"""A BenchMARL run's saved policies (``train_benchmarl`` writes it once the run is done)."""


def _scores(summary: dict[str, Any]) -> dict[str, float]:
    out = {k: summary[k] for k in ("success_rate", "tracked_fraction", "team_return")}
    if TARGET in summary["returns"]:  # the learned target played
        out["target_return"] = summary["returns"][TARGET]
    return out


def _cached(
    folder: Path, key: dict, compute: Callable[[], dict], has_network: bool
) -> dict[str, Any]:
    def compute_or_refuse() -> dict[str, Any]:
        if not has_network:
            raise InputError(
                f"{folder}: a run record (no networks) whose {EVAL_FILE} holds no "
                f"evaluation of this kind ({key['episodes']} episodes per opponent, "
                f"{key['targets']} and {key['team']}); evaluate where the run was trained, "
                "or train it again"
            )
        return compute()

    return cached_json(folder / EVAL_FILE, key, compute_or_refuse, "record")


def _eval_key(episodes: int, run: str) -> dict[str, Any]:
    return {
        "episodes": episodes,
        "seed": EVAL_SEED,
        "targets": list(TARGETS),
        "team": TEAM,
        "run": run,
    }


def evaluate_needsrl(run: str, episodes: int) -> dict[str, Any]:
    """A needsrl run's final team against :data:`TARGETS`, its target against :data:`TEAM`."""
    folder = Path(run)
    counters = run_counters(folder)  # from its checkpoint, or from its record

    def compute() -> dict[str, Any]:
        n = min(EVAL_ENVS, episodes)
        out = {t: _scores(evaluate_run(folder, episodes, target=t, num_envs=n)) for t in TARGETS}
        out[TEAM] = _scores(evaluate_run(folder, episodes, team=TEAM, num_envs=n))
        return {
            "evaluations": out,
            "env_steps": counters["env_steps"],
            "train_minutes": counters["elapsed"] / 60,
        }

    key = _eval_key(episodes, f"{counters['env_steps']}@{counters['update']}")
    return _cached(folder, key, compute, has_network(folder))


def evaluate_benchmarl(folder: str, episodes: int) -> dict[str, Any]:
    """A BenchMARL run's saved team against :data:`TARGETS`, its target against :data:`TEAM`."""
    from needsrl.experiments.baselines_records import saved_benchmarl
    from needsrl.interop.benchmarl_eval import TARGET_GROUP, BenchmarlActor, load_experiment
    from needsrl.interop.benchmarl_task import TEAM_GROUPS, env_config

    path = Path(folder)
    saved = saved_benchmarl(path)  # its policies, or its record
    if saved is None:
        raise InputError(f"{path}: no {POLICY_FILE} and no run record; the run has not finished")

    def compute() -> dict[str, Any]:
        experiment = load_experiment(path / POLICY_FILE)
        config = env_config(saved["settings"]["env"])
        plays = [(t, t, BenchmarlActor(experiment, TEAM_GROUPS)) for t in TARGETS]
        team = JointActor(ScriptedTeam(TEAM), BenchmarlActor(experiment, [TARGET_GROUP]))
        out = {}
        for name, scripted, actor in [*plays, (TEAM, None, team)]:
            env = VectorTrackingEnv(
                config, min(EVAL_ENVS, episodes), target_policy=scripted, autoreset=False
            )
            try:
                out[name] = _scores(play_episodes(env, episodes, actor, EVAL_SEED).summary())
            finally:
                env.close()
        return {
            "evaluations": out,
            "env_steps": saved["total_frames"],
            "train_minutes": saved["meta"]["train_seconds"] / 60,
        }

    key = _eval_key(episodes, saved["meta"]["run_id"])
    return _cached(path, key, compute, (path / POLICY_FILE).is_file())
