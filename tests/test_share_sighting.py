"""``EnvConfig.share_sighting``: the link carries each team robot's sighting of the target."""

from __future__ import annotations

import numpy as np
import torch
from conftest import place
from pettingzoo.test import parallel_api_test

from needsrl import TARGET, UAV, UGV, EnvConfig, make_env, make_vector_env
from needsrl.agents.config import AgentConfig
from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.env.spaces import SHARED_SIGHTING, TARGET_VECTOR, TEAM_VECTOR

SHARED = slice(len(TEAM_VECTOR), len(TEAM_VECTOR) + len(SHARED_SIGHTING))


def test_off_by_default_and_in_the_team_vector_only_when_on():
    env = make_env(EnvConfig())
    assert env.observation_space(UGV)["vector"].shape == (len(TEAM_VECTOR),)
    env.close()
    env = make_env(EnvConfig.preset("occluded", share_sighting=True))
    for a in (UAV, UGV):
        assert env.observation_space(a)["vector"].shape == (len(TEAM_VECTOR) + 3,)
    assert env.observation_space(TARGET)["vector"].shape == (len(TARGET_VECTOR),)
    env.close()


def test_the_env_keeps_the_parallel_api_with_it():
    env = make_env(EnvConfig.preset("occluded", share_sighting=True))
    parallel_api_test(env, num_cycles=120)
    env.close()


def test_each_robot_is_told_where_its_teammate_sees_the_target():
    """Over random episodes: the block is the teammate's sighting while the link is up,
    zeros otherwise, and the offset is the target's from this robot."""
    cfg = EnvConfig.preset("occluded", share_sighting=True)
    env = make_env(cfg)
    reach = cfg.comm_range + cfg.uav.obs_range
    rng = np.random.default_rng(0)
    told = {UAV: 0, UGV: 0}
    for seed in range(4):
        obs, infos = env.reset(seed=seed)
        while env.agents:
            p = env.world_state().positions
            for a, mate in ((UAV, UGV), (UGV, UAV)):
                block = obs[a]["vector"][SHARED]
                assert obs[a]["vector"] in env.observation_space(a)["vector"]
                if infos[mate]["in_view"] and infos[a]["comm_link"]:
                    told[a] += 1
                    assert block[0] == 1
                    np.testing.assert_allclose(block[1:] * reach, p[TARGET] - p[a], atol=1e-5)
                else:
                    assert not block.any()
            actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
            obs, _, _, _, infos = env.step(actions)
    env.close()
    assert told[UGV] >= 100 and told[UAV] >= 1, told  # the UAV sees the target most steps


def test_the_networks_take_the_wider_vector():
    torch.manual_seed(0)
    env = make_vector_env(EnvConfig.preset("occluded", share_sighting=True), 4)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = NeedsAgents(spaces, AgentConfig(), env.possible_agents)
    obs, _ = env.reset(seed=0)
    with torch.inference_mode():
        dec = agents.act(
            {a: to_torch(o) for a, o in obs.items()}, agents.initial_states(4), torch.ones(4)
        )
    env.close()
    for d in dec.values():
        assert torch.isfinite(d.action).all()


def test_a_sighting_at_the_far_edge_of_the_link_stays_inside_the_space():
    """The UAV sees the target 9.9 m away, the UGV 14.9 m beyond the UAV on the far side:
    the farthest the UGV can be told of, inside its Box (and, in an empty arena, seen)."""
    cfg = EnvConfig(share_sighting=True, n_obstacles=0, arena_size=40.0)
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        place(env, [[0.0, 0.0], [-14.9, 0.0], [9.9, 0.0]])
        obs, *_ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
        p = env.world_state().positions
        block = obs[UGV]["vector"][SHARED]
        assert block[0] == 1, "the UAV sees the target and the link is up"
        assert obs[UGV]["vector"] in env.observation_space(UGV)["vector"]
        reach = cfg.comm_range + cfg.uav.obs_range
        np.testing.assert_allclose(block[1:] * reach, p[TARGET] - p[UGV], atol=1e-5)
        assert abs(block[1]) > 0.95  # at the edge: the scale leaves no room to spare
    finally:
        env.close()
