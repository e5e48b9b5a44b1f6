"""Evaluation episodes with their paths: every robot's position at every step.

The same loop, seeds and actors as :func:`needsrl.experiments.episodes.play_episodes`, so
path ``k`` is evaluation episode ``k``; it backs the trajectory figures (Figs. 3, 4b) and
the distance between intervened and un-intervened trajectories.
"""

from __future__ import annotations

import numpy as np

from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import Actor, EpisodeLog, StepHook, play_episodes


def play_paths(
    env: VectorTrackingEnv,
    episodes: int,
    actor: Actor,
    seed: int,
    on_step: StepHook | None = None,
) -> tuple[EpisodeLog, np.ndarray]:
    """``play_episodes`` plus the paths ``[episodes, T + 1, 3, 2]`` (start, then each step;
    robots in ``ROBOTS`` order). ``env`` must be in-process with ``autoreset=False``.
    ``on_step`` is called after each step too (e.g. to draw a batch's last frame)."""
    if env.autoreset:
        raise ValueError("play_paths needs autoreset=False (the last step's paths stay)")
    batches: list[np.ndarray] = []
    steps = env.config.max_steps

    def keep(env: VectorTrackingEnv, rewards: dict, infos: dict) -> None:
        if infos[env.possible_agents[0]]["step"][0] >= steps:  # the batch's last step
            batches.append(env.trails())
        if on_step is not None:
            on_step(env, rewards, infos)

    log = play_episodes(env, episodes, actor, seed, on_step=keep)
    paths = np.concatenate(batches)[:episodes]
    return log, paths


def mean_path_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per episode, the mean distance between two runs' positions at the same step, over
    steps and robots: ``[E, T + 1, 3, 2]`` twice -> ``[E]``."""
    return np.linalg.norm(a - b, axis=-1).mean(axis=(1, 2))
