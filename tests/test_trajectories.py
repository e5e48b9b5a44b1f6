"""Paths of evaluation episodes: the same episodes whatever the batch, and their distance."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import ScriptedTeam
from needsrl.experiments.trajectories import mean_path_distance, play_paths
from needsrl.world.config import EnvConfig

SHORT = EnvConfig(max_steps=15)


def _paths(worlds: int, episodes: int, seed: int = 50):
    env = VectorTrackingEnv(SHORT, worlds, target_policy="evasive", autoreset=False)
    try:
        return play_paths(env, episodes, ScriptedTeam("greedy_pursuit"), seed)
    finally:
        env.close()


def test_path_k_is_evaluation_episode_k_whatever_the_batch():
    log, paths = _paths(2, 3)  # two batches, the second cut to one episode
    assert paths.shape == (3, 16, 3, 2)
    for k in range(3):
        alone_log, alone = _paths(1, 1, seed=50 + k)
        np.testing.assert_array_equal(paths[k], alone[0])
        assert log.returns["uav_0"][k] == pytest.approx(alone_log.returns["uav_0"][0])
    # The robots move, and no step is left at zeros.
    assert (np.abs(np.diff(paths, axis=1)).sum(-1) > 0).any()
    assert not (paths == 0).all(-1).any()


def test_mean_path_distance():
    a = np.zeros((2, 4, 3, 2))
    b = a.copy()
    b[1, :, :, 0] = 3.0  # episode 1: every robot 3 m away at every step
    np.testing.assert_allclose(mean_path_distance(a, b), [0.0, 3.0])


def test_paths_need_an_env_without_autoreset():
    env = VectorTrackingEnv(SHORT, 1, target_policy="evasive")
    try:
        with pytest.raises(ValueError, match="autoreset"):
            play_paths(env, 1, ScriptedTeam("greedy_pursuit"), 0)
    finally:
        env.close()
