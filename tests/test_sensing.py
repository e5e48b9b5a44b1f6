"""Semantic maps against Bullet's own ray casts, occlusion, and the communication gate."""

from __future__ import annotations

import numpy as np
from conftest import place

from needsrl import EnvConfig, make_env
from needsrl.sensing.check import map_agreement
from needsrl.sensing.maps import (
    CHANNELS,
    FREE,
    LOW_OBSTACLE,
    TALL_OBSTACLE,
    TARGET_ROBOT,
    TEAM_ROBOT,
    UNKNOWN,
)


def test_maps_agree_with_bullet_rays_on_random_layouts():
    agreement = map_agreement(EnvConfig(), layouts=6, poses=15, seed=11)
    print("map/Bullet agreement:", agreement)
    for robot in ("uav_0", "ugv_0", "target_0"):
        assert agreement[robot] == 1.0, agreement


def test_maps_agree_with_bullet_in_a_dense_layout():
    cfg = EnvConfig(n_obstacles=25, obstacle_side=(2.5, 5.0))
    agreement = map_agreement(cfg, layouts=4, poses=15, seed=3)
    assert min(agreement[r] for r in ("uav_0", "ugv_0", "target_0")) == 1.0, agreement


def codes(obs_map: np.ndarray) -> np.ndarray:
    return obs_map.argmax(0)


def test_occluded_cells_are_unknown_not_free():
    # One tall block from 1.05 m to 1.55 m ahead of the UGV (heading +x).
    cfg = EnvConfig(layout=((1.3, 0.0, 0.5, 5.0),))
    env = make_env(cfg)
    env.reset(seed=0)
    place(env, [[-15, -15], [0.0, 0.0], [15, 15]], headings=[0, 0, 0])
    obs = env.core.observe().obs
    m = codes(obs["ugv_0"]["map"][0])
    h = env.core.sensors["ugv_0"].half_cells  # centre column
    # Row r covers forward (r + 0.5) * 0.25 m: rows 0-3 are free, row 4 (1.125 m) is the
    # block's face (its ray stops half a cell short, at 1.0 m), rows behind it are hidden.
    assert (m[:4, h] == FREE).all()
    assert m[4, h] == TALL_OBSTACLE
    assert (m[5:, h] == UNKNOWN).all()
    # A column beside the block is as if the block were not there (within range and FOV).
    template = env.core.sensors["ugv_0"].template
    assert (m[:, h + 4] == template[:, h + 4]).all() and (m[2:7, h + 4] == FREE).all()


def test_uav_map_classifies_low_and_tall_and_marks_robots():
    cfg = EnvConfig(layout=((3.0, 0.0, 2.0, 1.0), (-3.0, 0.0, 2.0, 6.0)))
    env = make_env(cfg)
    env.reset(seed=0)
    place(env, [[0.0, 0.0], [0.0, 4.0], [0.0, -5.0]])
    m = codes(env.core.observe().obs["uav_0"]["map"][0])
    h = env.core.sensors["uav_0"].half_cells
    assert m[h + 3, h] == LOW_OBSTACLE  # rows grow along +x for the world-aligned UAV
    assert m[h - 3, h] == TALL_OBSTACLE
    assert m[h, h + 4] == TEAM_ROBOT  # columns grow along +y
    assert m[h, h - 5] == TARGET_ROBOT
    assert m[0, 0] == UNKNOWN  # a corner beyond the 10 m range
    assert len(CHANNELS) == 6


def test_front_view_shows_target_only_in_field_of_view():
    env = make_env(EnvConfig(layout=()))
    env.reset(seed=0)
    place(env, [[-15, -15], [0.0, 0.0], [1.5, 0.0]], headings=[0, 0, 0])
    batch = env.core.observe()
    assert (codes(batch.obs["ugv_0"]["map"][0]) == TARGET_ROBOT).sum() == 1
    assert batch.infos["ugv_0"]["in_view"][0]
    place(env, [[-15, -15], [0.0, 0.0], [-1.5, 0.0]], headings=[0, 0, 0])  # behind it
    batch = env.core.observe()
    assert (codes(batch.obs["ugv_0"]["map"][0]) == TARGET_ROBOT).sum() == 0
    assert not batch.infos["ugv_0"]["in_view"][0]


def test_target_hidden_behind_obstacle_is_not_in_view():
    env = make_env(EnvConfig(layout=((1.0, 0.0, 0.6, 2.0),)))
    env.reset(seed=0)
    place(env, [[-15, -15], [0.0, 0.0], [1.8, 0.0]], headings=[0, 0, 0])
    assert not env.core.observe().infos["ugv_0"]["in_view"][0]


def test_communication_is_gated_by_range():
    env = make_env(EnvConfig(layout=()))
    env.reset(seed=0)
    for gap, linked in [(14.0, True), (16.0, False)]:
        place(env, [[-7.0, 0.0], [-7.0 + gap, 0.0], [-5.0, 0.0]])
        obs = env.core.observe().obs
        uav, ugv = obs["uav_0"], obs["ugv_0"]
        assert uav["comm"][0, 0] == float(linked)
        if linked:
            assert np.array_equal(uav["comm_map"][0], ugv["map"][0])
            assert np.array_equal(ugv["comm_map"][0], uav["map"][0])
            assert np.array_equal(uav["comm"][0, 1:7], ugv["own_needs"][0])
            # The teammate's pose registers its map: offset in world axes / comm_range,
            # then its heading (the UAV keeps yaw 0).
            heading = env.core.heading[0, 1]
            pose = [gap / 15.0, 0.0, np.cos(heading), np.sin(heading)]
            assert np.allclose(uav["comm"][0, 7:], pose, atol=1e-6)
            assert np.allclose(ugv["comm"][0, 7:], [-gap / 15.0, 0.0, 1.0, 0.0], atol=1e-6)
        else:
            assert not uav["comm_map"].any() and not ugv["comm_map"].any()
            assert not uav["comm"].any() and not ugv["comm"].any()
