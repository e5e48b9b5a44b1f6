"""The occluded scenario: the UAV's line of sight, its Bullet cross-check, and the preset."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import place
from pettingzoo.test import parallel_api_test

from needsrl import EnvConfig, make_env, make_vector_env
from needsrl.configs import InputError, apply_overrides, from_dict, parse_cli_overrides
from needsrl.env.core import TrackingCore
from needsrl.sensing.check import bullet_terrain, hidden_share, map_agreement
from needsrl.sensing.maps import TARGET_ROBOT, TEAM_ROBOT, UNKNOWN
from needsrl.training.config import TrainConfig
from needsrl.world.config import SCENARIO_PRESETS
from needsrl.world.geometry import sight_blocked
from needsrl.world.layout import sample_free_point

GRAZE = 1e-3
"""Metres: Bullet's ray cast misses a box corner it clips by less than about this (its
convex ray cast stops within a tolerance), where the exact slab test counts a hit."""


# --- the Bullet cross-check -------------------------------------------------------------------
def test_occluded_uav_map_agrees_with_bullet_cell_by_cell():
    """Every cell agrees, except cells whose sight ray clips a box corner by under GRAZE.

    A cell of the second kind is one whose code changes when every box shrinks or grows by
    GRAZE; the test requires all disagreements to be of that kind and rare.
    """
    cfg = EnvConfig.preset("occluded")
    core = TrackingCore(cfg, 1)
    sensor = core.sensors["uav_0"]
    rng = np.random.default_rng(5)
    cells = disagree = hidden = in_range = 0
    try:
        for k in range(4):
            core.reset(0, 100 + k)
            world = core.physics[0]
            for body in world.robot_ids.values():
                p.removeBody(body, physicsClientId=world.client)
            world.robot_ids = {}
            lo, hi, bc, hts = core.lo[0], core.hi[0], core.box_codes[0], core.heights[0]
            for _ in range(12):
                pos = sample_free_point(core.layouts[0], rng, cfg.uav.radius)
                ours = sensor.terrain(lo, hi, bc, pos, 0.0, hts)
                ref = bullet_terrain(core, 0, sensor, pos, 0.0)
                small = sensor.terrain(lo + GRAZE, hi - GRAZE, bc, pos, 0.0, hts - GRAZE)
                big = sensor.terrain(lo - GRAZE, hi + GRAZE, bc, pos, 0.0, hts + GRAZE)
                off = ours != ref
                assert (small != big)[off].all(), np.argwhere(off & (small == big))
                cells, disagree = cells + ours.size, disagree + int(off.sum())
                hidden += int((ours.reshape(-1)[sensor.cell_index] == UNKNOWN).sum())
                in_range += len(sensor.cell_index)
    finally:
        core.close()
    assert disagree <= cells * 1e-3, (disagree, cells)
    assert hidden > 0.3 * in_range  # the views compared do hide cells


def test_map_agreement_reports_the_occluded_scenario():
    occluded = map_agreement(EnvConfig.preset("occluded"), layouts=2, poses=6, seed=2)
    assert min(occluded[r] for r in ("uav_0", "ugv_0", "target_0")) >= 0.999, occluded


def test_the_preset_hides_much_more_than_the_paper_mix():
    assert hidden_share(EnvConfig(), 4, 10) == {"cells": 0.0, "free": 0.0}
    paper_mix = hidden_share(EnvConfig(scenario="occluded"), 10, 20, seed=1)
    preset = hidden_share(EnvConfig.preset("occluded"), 10, 20, seed=1)
    assert 0.25 < preset["free"] < 0.5 and preset["free"] > 1.8 * paper_mix["free"]
    assert preset["cells"] > preset["free"]  # a tall block's interior is hidden too


# --- seeing robots ----------------------------------------------------------------------------
def _observe(cfg: EnvConfig, positions, headings=(0.0, 0.0, 0.0)):
    env = make_env(cfg)
    env.reset(seed=0)
    place(env, positions, headings=list(headings))
    batch = env.core.observe()
    env.close()
    return batch


def _codes(batch, agent: str = "uav_0") -> np.ndarray:
    return batch.obs[agent]["map"][0].argmax(0)


# UAV at the origin; the target 5 m along +x, the UGV 5 m along +y, far from each other.
ROBOTS_AT = [[0.0, 0.0], [0.0, 5.0], [5.0, 0.0]]


@pytest.mark.parametrize("scenario", ["paper", "occluded"])
def test_a_tall_block_hides_the_target_and_the_ugv_only_when_occluded(scenario):
    tall = ((3.0, 0.0, 1.0, 6.0), (0.0, 3.0, 1.0, 4.0))  # in front of each robot
    batch = _observe(EnvConfig(scenario=scenario, layout=tall), ROBOTS_AT)
    seen = scenario == "paper"
    info = batch.infos["uav_0"]
    assert info["in_view"][0] == seen and info["tracked"][0] == seen
    assert batch.obs["uav_0"]["vector"][0, 6] == float(seen)  # target_in_view
    m = _codes(batch)
    assert ((m == TARGET_ROBOT).sum(), (m == TEAM_ROBOT).sum()) == (int(seen), int(seen))
    h = 10  # the UAV's centre cell; rows grow along +x, columns along +y
    assert (m[h + 5, h] == UNKNOWN) == (not seen) and (m[h, h + 5] == UNKNOWN) == (not seen)
    growth = batch.infos["uav_0"]["needs"][0, 2]
    assert (growth == -1.0) == (not seen)  # Eq. 3: -1 out of view


def test_a_low_block_at_a_steep_angle_hides_nothing():
    low = EnvConfig(scenario="occluded", layout=((1.5, 0.0, 1.0, 1.0),))  # x from 1 to 2 m
    batch = _observe(low, [[0.0, 0.0], [-5.0, 5.0], [3.0, 0.0]])
    assert batch.infos["uav_0"]["in_view"][0] and (_codes(batch) == TARGET_ROBOT).sum() == 1
    # The same block 2 m high reaches the sight line (1.2 m high above its far face).
    high = EnvConfig(scenario="occluded", layout=((1.5, 0.0, 1.0, 2.0),))
    batch = _observe(high, [[0.0, 0.0], [-5.0, 5.0], [3.0, 0.0]])
    assert not batch.infos["uav_0"]["in_view"][0]


def test_episode_success_follows_occluded_sight():
    tall = ((3.0, 0.0, 1.0, 6.0),)
    for scenario, success in (("paper", True), ("occluded", False)):
        env = make_env(EnvConfig(scenario=scenario, layout=tall, max_steps=3))
        env.reset(seed=0)
        place(env, [[0.0, 0.0], [-6.0, 6.0], [5.0, 0.0]])
        for _ in range(3):
            _, _, _, trunc, infos = env.step({a: np.zeros(2) for a in env.agents})
        assert all(trunc.values())
        assert infos["uav_0"]["success"] == success
        assert infos["uav_0"]["tracked_fraction"] == float(success)
        env.close()


def test_sight_blocked_is_the_3d_slab_test():
    lo, hi = np.array([[1.0, -0.5]]), np.array([[2.0, 0.5]])
    eye = np.array([0.0, 0.0, 3.0])
    for height, target, blocked in [
        (1.0, [3.0, 0.0, 0.3], False),  # over a low block
        (2.0, [3.0, 0.0, 0.3], True),
        (6.0, [3.0, 0.0, 2.9], True),  # a tall block hides even a high point behind it
        (6.0, [3.0, 2.0, 0.3], False),  # beside it
        (1.0, [1.5, 0.0, 1.02], False),  # its own top, just above it
    ]:
        got = sight_blocked(eye, np.array(target), lo, hi, np.array([height]))
        assert bool(got) == blocked, (height, target)


# --- the paper path -----------------------------------------------------------------------------
def _rollout(cfg: EnvConfig, heights: float | None = None) -> list:
    env = make_vector_env(cfg, 2)
    rng = np.random.default_rng(3)
    out = [env.reset(seed=7)[0]]
    for _ in range(20):
        if heights is not None:
            env._core.heights[:] = heights
        actions = {a: rng.uniform(-1, 1, (2, 2)) for a in env.possible_agents}
        obs, rewards, _, _, infos = env.step(actions)
        out += [obs, rewards, {a: infos[a]["in_view"] for a in env.possible_agents}]
    env.close()
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(a, b)


def test_paper_observations_do_not_depend_on_the_scenario_machinery():
    scenarioless = from_dict(EnvConfig, {"max_steps": 100})  # a config file without it
    assert scenarioless == EnvConfig() == EnvConfig.preset("paper")
    base = _rollout(scenarioless)
    assert _same(base, _rollout(EnvConfig(scenario="paper")))
    # The paper path never reads the boxes' heights: absurd ones change nothing there ...
    assert _same(base, _rollout(EnvConfig(), heights=1e3))
    # ... while the occluded sight reads them (everything behind a box is hidden).
    occluded = EnvConfig(scenario="occluded")
    assert not _same(_rollout(occluded), _rollout(occluded, heights=1e3))


def test_parallel_api_occluded():
    parallel_api_test(make_env(scenario="occluded"), num_cycles=100)


# --- the preset machinery ---------------------------------------------------------------------
PRESET = SCENARIO_PRESETS["occluded"]


def _mix(cfg: EnvConfig) -> dict:
    return {k: getattr(cfg, k) for k in PRESET}


def test_the_preset_applies_through_from_dict_and_overrides():
    direct = EnvConfig(scenario="occluded")  # the sight model only
    assert direct.occluded and _mix(direct) != PRESET
    full = EnvConfig.preset("occluded")
    assert full.occluded and _mix(full) == PRESET
    assert from_dict(EnvConfig, {"scenario": "occluded"}) == full
    assert apply_overrides(EnvConfig(), {"scenario": "occluded"}) == full
    assert make_env(scenario="occluded").config == full
    cli = parse_cli_overrides(["env.scenario=occluded"])
    assert apply_overrides(TrainConfig(), cli).env == full
    assert from_dict(TrainConfig, {"env": {"scenario": "occluded"}}).env == full
    # Selecting paper restores the paper mix over an occluded config.
    assert apply_overrides(full, {"scenario": "paper"}) == EnvConfig()


def test_explicit_values_win_over_the_preset():
    assert from_dict(EnvConfig, {"scenario": "occluded", "n_obstacles": 9}).n_obstacles == 9
    assert EnvConfig.preset("occluded", tall_fraction=0.1).tall_fraction == 0.1
    for overrides in (
        {"scenario": "occluded", "n_obstacles": 9},
        {"n_obstacles": 9, "scenario": "occluded"},
    ):
        cfg = apply_overrides(EnvConfig(), overrides)
        assert cfg.n_obstacles == 9 and cfg.tall_fraction == PRESET["tall_fraction"]
    # A preset applies only when the scenario is given, not on every rebuild of a config.
    custom = EnvConfig.preset("occluded", n_obstacles=9)
    assert apply_overrides(custom, {"max_steps": 50}).n_obstacles == 9
    env = make_env(scenario="occluded", tall_fraction=0.2)
    assert env.config.tall_fraction == 0.2 and env.config.n_obstacles == PRESET["n_obstacles"]


@pytest.mark.parametrize(
    "build",
    [
        lambda: EnvConfig(scenario="foggy"),
        lambda: EnvConfig.preset("foggy"),
        lambda: from_dict(EnvConfig, {"scenario": "foggy"}),
        lambda: apply_overrides(EnvConfig(), {"scenario": "foggy"}),
        lambda: apply_overrides(EnvConfig(), {"scenario": ["occluded"]}),
    ],
)
def test_a_bad_scenario_is_refused_by_field_name(build):
    with pytest.raises(InputError, match=r"^scenario: .*allowed"):
        build()


def test_a_bad_nested_scenario_names_its_path():
    with pytest.raises(InputError, match=r"^env\.scenario: .*allowed: one of \('paper'"):
        apply_overrides(TrainConfig(), {"env.scenario": "foggy"})


def test_the_target_starts_in_the_uavs_sight_in_occluded():
    """Table 1's "inside the UAV's view" includes the line of sight: no episode is lost
    before its first step (before this check, 13% of occluded resets hid the target)."""
    import needsrl

    env = needsrl.make_vector_env(num_envs=20, scenario="occluded")
    seen = []
    for k in range(10):
        _, infos = env.reset(seed=100 * k)
        seen += infos["uav_0"]["in_view"].tolist()
    env.close()
    assert len(seen) == 200 and all(seen)
