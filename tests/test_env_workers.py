"""Training worlds in subprocesses (``env_workers``): the same run bit for bit as in-process,
resumable across the two, with the worlds' states, episode starts and replays over the pipes."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from test_ppo import _metrics, small
from test_training_faults import _run

from needsrl.configs import InputError, apply_overrides
from needsrl.env.vector import VectorTrackingEnv
from needsrl.world.config import EnvConfig

BOTH_SPARRING = {"num_envs": 4, "sparring_fraction": 0.25, "target_sparring_fraction": 0.25}
"""World 3 has a scripted target and world 2 a scripted team: their states cross the pipes."""


def test_a_run_on_subprocess_worlds_is_the_in_process_run(tmp_path):
    cfg = small(torch_threads=1, checkpoint_every=1, **BOTH_SPARRING)
    _run(cfg, tmp_path / "in_process")
    _run(apply_overrides(cfg, {"env_workers": 2}), tmp_path / "workers")
    assert _metrics(tmp_path / "workers") == _metrics(tmp_path / "in_process")
    # Half in this process, the rest on workers: where the worlds run is a resumable field.
    half = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update})
    _run(half, tmp_path / "moved")
    _run(apply_overrides(cfg, {"env_workers": 3}), tmp_path / "moved", resume=True)
    assert _metrics(tmp_path / "moved") == _metrics(tmp_path / "in_process")


def test_world_states_episode_starts_and_replay_match_in_process():
    cfg = EnvConfig(max_steps=6)
    a, b = VectorTrackingEnv(cfg, 5), VectorTrackingEnv(cfg, 5, workers=2)
    try:
        a.reset(seed=3)
        b.reset(seed=3)
        rng = np.random.default_rng(0)
        for _ in range(8):  # past one episode's end: the starts are the second episodes'
            acts = {ag: rng.uniform(-1, 1, (5, 2)) for ag in a.possible_agents}
            a.step(acts)
            b.step(acts)
        order = [4, 0, 3, 3]  # either worker's worlds, out of order, one twice
        for sa, sb in zip(a.world_states(order), b.world_states(order), strict=True):
            assert sb.step == sa.step and sb.sees_target == sa.sees_target
            for robot in sa.positions:
                assert np.array_equal(sb.positions[robot], sa.positions[robot])
            assert np.array_equal(sb.layout.obstacles, sa.layout.obstacles)
        # One layout object a world's episode long, as in-process: a scripted policy keeps
        # its cost fields while ``state.layout`` is the layout it planned on.
        first = b.world_state(1).layout
        for env in (a, b):
            env.step({ag: np.zeros((5, 2)) for ag in env.possible_agents})
        assert b.world_state(1).layout is first and b.world_state(1).config is b.config
        starts = a.episode_starts()
        assert b.episode_starts() == starts
        oa, _ = a.replay_episode_starts(starts)
        ob, _ = b.replay_episode_starts(starts)
        for ag in oa:
            for k in oa[ag]:
                assert np.array_equal(oa[ag][k], ob[ag][k])
        with pytest.raises(InputError, match="index: got 5; allowed: a world, 0 to 4"):
            b.world_state(5)
        with pytest.raises(InputError, match="states: got 2 worlds"):
            b.replay_episode_starts(starts[:2])
    finally:
        a.close()
        b.close()


def test_a_ctrl_c_to_the_process_group_leaves_the_workers_stepping():
    # The trainer finishes its rollout and checkpoints the worlds on the first Ctrl-C,
    # which reaches every process of the group: the workers must outlive it.
    env = VectorTrackingEnv(EnvConfig(max_steps=5), 2, workers=1)
    try:
        env.reset(seed=0)
        os.kill(env._procs[0].pid, signal.SIGINT)
        obs, *_ = env.step({ag: np.zeros((2, 2)) for ag in env.possible_agents})
        assert obs["uav_0"]["map"].shape[0] == 2
        assert len(env.episode_starts()) == 2
    finally:
        env.close()


@pytest.mark.parametrize("value", [-1, 5, 1.5])
def test_env_workers_is_refused_outside_its_range(value):
    with pytest.raises(InputError, match=r"env_workers: got .*; allowed: an integer from 0"):
        small(num_envs=4, env_workers=value)
