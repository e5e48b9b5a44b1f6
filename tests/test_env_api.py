"""PettingZoo API conformance, observation spaces, determinism and the vector env."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from needsrl import ROBOTS, TEAM, EnvConfig, make_env, make_vector_env


def test_parallel_api_three_agents():
    env = make_env()
    assert env.possible_agents == list(ROBOTS)
    parallel_api_test(env, num_cycles=250)


def test_parallel_api_env_driven_target():
    env = make_env(target_policy="evasive")
    assert env.possible_agents == list(TEAM)
    parallel_api_test(env, num_cycles=250)


@pytest.mark.parametrize("target_policy", [None, "evasive"])
def test_parallel_seed(target_policy):
    parallel_seed_test(lambda: make_env(target_policy=target_policy), num_cycles=250)


def test_observations_inside_spaces_every_step():
    env = make_env()
    rng = np.random.default_rng(0)
    for episode in range(8):
        obs, infos = env.reset(seed=episode)
        while True:
            for a in env.possible_agents:
                space = env.observation_space(a)
                assert space.contains(obs[a]), (episode, a, obs[a])
            if not env.agents:
                break
            # Extreme actions as well as random ones: bounds must hold at full speed.
            actions = {
                a: rng.choice([-1.0, 1.0], size=2) if rng.random() < 0.3 else rng.uniform(-1, 1, 2)
                for a in env.agents
            }
            obs, _, _, _, infos = env.step(actions)


def test_spaces_are_cached_and_shaped_per_table_1():
    env = make_env()
    uav, ugv = env.observation_space("uav_0"), env.observation_space("ugv_0")
    assert env.observation_space("uav_0") is uav
    assert env.action_space("ugv_0") is env.action_space("ugv_0")
    # UAV: top-down 10 m at 1 m cells -> 21 x 21; UGV: 2 m ahead at 0.25 m -> 8 x 17.
    assert uav["map"].shape == (6, 21, 21) and uav["map"].dtype == np.uint8
    assert ugv["map"].shape == (6, 8, 17)
    assert uav["comm_map"].shape == ugv["map"].shape
    assert "comm" not in env.observation_space("target_0").spaces
    obs, _ = env.reset(seed=0)
    for a in ROBOTS:
        m = obs[a]["map"]
        assert (m.sum(0) == 1).all(), "one-hot: exactly one category per cell"


def _rollout(seed, steps=60, target_policy=None):
    env = make_env(target_policy=target_policy)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    trace = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, _, _, _ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        trace.append(obs)
        rewards.append(r)
        if not env.agents:
            obs, _ = env.reset()
    positions = env.core.trails[0].copy()
    env.close()
    return trace, rewards, positions


@pytest.mark.parametrize("target_policy", [None, "evasive"])
def test_same_seed_bit_identical(target_policy):
    a, ra, pa = _rollout(7, 150, target_policy)  # crosses an episode boundary
    b, rb, pb = _rollout(7, 150, target_policy)
    for oa, ob in zip(a, b, strict=True):
        for agent in oa:
            for key in oa[agent]:
                assert np.array_equal(oa[agent][key], ob[agent][key]), (agent, key)
    assert ra == rb
    assert np.array_equal(pa, pb)
    c, _, _ = _rollout(8, 5, target_policy)
    assert not np.array_equal(a[0]["uav_0"]["vector"], c[0]["uav_0"]["vector"])


def test_reseeding_a_used_env_matches_a_fresh_one():
    env = make_env()
    env.reset(seed=1)
    for _ in range(30):
        env.step({a: np.ones(2) for a in env.agents})
    fresh, _, _ = _rollout(3, 10)
    obs, _ = env.reset(seed=3)
    assert all(np.array_equal(obs[a][k], fresh[0][a][k]) for a in obs for k in obs[a])


def test_truncation_at_max_steps_and_success_flag():
    env = make_env(EnvConfig(max_steps=12))
    env.reset(seed=0)
    tracked = []
    for t in range(12):
        assert env.agents
        _, _, term, trunc, infos = env.step({a: np.zeros(2) for a in env.agents})
        tracked.append(infos["uav_0"]["tracked"])
        assert not any(term.values())
        assert all(trunc.values()) == (t == 11)
    assert env.agents == []
    assert infos["uav_0"]["success"] == all(tracked)
    assert infos["uav_0"]["tracked_fraction"] == pytest.approx(np.mean(tracked))
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_infos_carry_needs_shares_and_labels(env):
    _, infos = env.reset(seed=2)
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    for a in ROBOTS:
        assert infos[a]["needs"].shape == (3,)
        assert infos[a]["shares"].sum() == pytest.approx(1.0)
    # Team labels are the target's true shares; the target's are the team's mean shares.
    assert np.allclose(infos["uav_0"]["train_label_other_shares"], infos["target_0"]["shares"])
    team = (infos["uav_0"]["shares"] + infos["ugv_0"]["shares"]) / 2
    assert np.allclose(infos["target_0"]["train_label_other_shares"], team)


def test_vector_env_matches_single_envs_and_seeds_are_distinct():
    cfg = EnvConfig(max_steps=15)
    venv = make_vector_env(cfg, 3)
    obs, _ = venv.reset(seed=10)
    singles = [make_env(cfg) for _ in range(3)]
    sobs = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    rng = np.random.default_rng(0)
    for t in range(20):  # crosses the autoreset at step 15
        for i in range(3):
            for a in venv.possible_agents:
                for k in obs[a]:
                    assert np.array_equal(obs[a][k][i], sobs[i][a][k]), (t, i, a, k)
        acts = {a: rng.uniform(-1, 1, (3, 2)) for a in venv.possible_agents}
        obs, rew, _, trunc, infos = venv.step(acts)
        for i, e in enumerate(singles):
            sobs[i], srew, _, strunc, sinfo = e.step({a: acts[a][i] for a in e.agents})
            assert rew["uav_0"][i] == srew["uav_0"]
            if strunc["uav_0"]:
                assert trunc["uav_0"][i]
                final = infos["final_observation"]["uav_0"]["vector"][i]
                assert np.array_equal(final, sobs[i]["uav_0"]["vector"])
                assert infos["final_info"]["uav_0"]["success"][i] == sinfo["uav_0"]["success"]
                sobs[i], _ = e.reset()
    assert not np.array_equal(obs["uav_0"]["vector"][0], obs["uav_0"]["vector"][1])
    venv.close()


def test_vector_env_subprocess_workers_match_in_process():
    cfg = EnvConfig(max_steps=10)
    a, b = make_vector_env(cfg, 3), make_vector_env(cfg, 3, workers=2)
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(12):
        acts = {ag: rng.uniform(-1, 1, (3, 2)) for ag in a.possible_agents}
        oa, ra, *_ = a.step(acts)
        ob, rb, *_ = b.step(acts)
        for ag in oa:
            assert np.array_equal(ra[ag], rb[ag])
            for k in oa[ag]:
                assert np.array_equal(oa[ag][k], ob[ag][k])
    a.close()
    b.close()


def test_bad_actions_are_named():
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="ugv_0.*NaN"):
        env.step({"uav_0": [0, 0], "ugv_0": [np.nan, 0], "target_0": [0, 0]})
    with pytest.raises(ValueError, match="target_0"):
        env.step({"uav_0": [0, 0], "ugv_0": [0, 0], "target_0": [np.inf, 0]})
    with pytest.raises(ValueError, match="no action.*uav_0"):
        env.step({"ugv_0": [0, 0], "target_0": [0, 0]})
    with pytest.raises(ValueError, match="uav_0.*shape"):
        env.step({"uav_0": [0, 0, 0], "ugv_0": [0, 0], "target_0": [0, 0]})
    venv = make_vector_env(EnvConfig(max_steps=5), 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="uav_0"):
        venv.step(
            {
                "uav_0": np.full((2, 2), np.nan),
                "ugv_0": np.zeros((2, 2)),
                "target_0": np.zeros((2, 2)),
            }
        )
    venv.close()


def test_starts_team_free_target_in_uav_view_destination_far():
    env = make_env()
    cfg = env.config
    for seed in range(20):
        env.reset(seed=seed)
        core = env.core
        p, layout = core.pos[0], core.layouts[0]
        assert (layout.clearance(p) >= cfg.ugv.radius + cfg.collision_distance - 1e-9).all()
        d_team = np.hypot(*(p[0] - p[1]))
        assert cfg.team_spawn_distance[0] - 1e-9 <= d_team <= cfg.team_spawn_distance[1] + 1e-9
        d_target = np.hypot(*(p[0] - p[2]))
        assert d_target <= cfg.uav.obs_range and d_target >= cfg.target_spawn_distance[0] - 1e-9
        assert np.hypot(*(core.destination[0] - p[2])) >= cfg.destination_min_distance
    env.close()


def test_vector_features_carry_target_orientation_and_destination():
    from conftest import place

    env = make_env(EnvConfig(layout=()))
    env.reset(seed=0)
    heading = 0.7
    place(env, [[0.0, 0.0], [-5.0, 0.0], [4.0, 3.0]], headings=[0.0, 0.0, heading])
    obs = env.core.observe().obs
    uav = obs["uav_0"]["vector"][0]
    # target_in_view, its orientation, its offset / obs_range in the UAV's (world) frame.
    assert uav[6] == 1.0
    assert np.allclose(uav[7:9], [np.cos(heading), np.sin(heading)], atol=1e-6)
    assert np.allclose(uav[9:11], [0.4, 0.3], atol=1e-6)
    ugv = obs["ugv_0"]["vector"][0]
    assert ugv[6] == 0.0 and not ugv[7:].any()  # 9 m away: out of its 2 m view, all zeros
    target = obs["target_0"]["vector"][0]
    rel = env.core.destination[0] - np.array([4.0, 3.0])
    # In world axes (the action's frame), not the heading frame the camera turns with.
    assert np.allclose(target[7:9], rel / env.config.goal_scale, atol=1e-6)
    assert np.isclose(target[9], np.hypot(*rel) / env.config.goal_scale, atol=1e-6)
    env.close()


def test_ugv_sees_the_target_offset_in_world_axes_whatever_its_heading():
    from conftest import place

    env = make_env(EnvConfig(layout=()))
    env.reset(seed=0)
    # UGV at (0, 0) facing +y (its camera turned by its last motion), target 1 m ahead of it.
    place(env, [[5.0, 5.0], [0.0, 0.0], [0.0, 1.0]], headings=[0.0, np.pi / 2, 0.0])
    ugv = env.core.observe().obs["ugv_0"]["vector"][0]
    assert ugv[6] == 1.0
    assert np.allclose(ugv[9:11], [0.0, 1.0 / env.config.ugv.obs_range], atol=1e-6)
    env.close()


def test_infos_carry_the_same_keys_at_reset_and_at_every_step():
    # Strict wrappers (TorchRL's PettingZooWrapper) size their specs from reset's infos.
    env = make_env(EnvConfig(max_steps=12))
    _, infos = env.reset(seed=4)
    keys = {a: set(i) for a, i in infos.items()}
    assert {"success", "tracked_fraction", "final_step"} <= keys["uav_0"]
    tracked = 0
    for step in range(1, 13):
        _, _, _, trunc, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert {a: set(i) for a, i in infos.items()} == keys, step
        info = infos["uav_0"]
        tracked += int(info["tracked"])
        assert info["success"] == (tracked == step)
        assert info["tracked_fraction"] == pytest.approx(tracked / step)
        assert info["final_step"] == (step == 12) == trunc["uav_0"]
    env.close()


@pytest.mark.parametrize("scenario", ["paper", "occluded"])
def test_the_global_state_lies_in_its_space_every_step_and_is_seeded(scenario):
    from needsrl.env.global_state import state_names

    config = EnvConfig.preset(scenario)
    runs = []
    for _ in range(2):
        env = make_env(config)
        states = []
        for episode in range(2):
            env.reset(seed=30 + episode)
            rng = np.random.default_rng(episode)
            while env.agents:
                states.append(env.state())
                env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
            states.append(env.state())
        assert len(state_names(config)) == env.state_space.shape[0]
        for s in states:
            assert env.state_space.contains(s), s[~((s >= -1) & (s <= 1))]
        ws = env.world_state()  # the last state's positions, as the privileged world has them
        np.testing.assert_allclose(
            states[-1][:2] * config.arena_size / 2, ws.positions["uav_0"], rtol=1e-6
        )
        env.close()
        runs.append(np.stack(states))
    np.testing.assert_array_equal(runs[0], runs[1])  # seeded: the same states again


def test_the_vector_env_gives_every_world_s_state():
    env = make_vector_env(EnvConfig(max_steps=5), num_envs=3)
    env.reset(seed=2)
    states = env.state()
    assert states.shape == (3, env.state_space.shape[0])
    assert all(env.state_space.contains(s) for s in states)
    assert not np.array_equal(states[0], states[1])  # three different worlds
    env.close()
