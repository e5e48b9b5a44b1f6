"""The held-out ``hide`` target: its cover is the env's own sight, and it does hide."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
from conftest import place

from needsrl import TARGET, UAV, EnvConfig, make_env
from needsrl.policies.cover import unseen_cells
from needsrl.policies.planning import CostField
from needsrl.world.layout import random_layout, sample_free_point


def test_a_cost_field_to_several_goals_is_the_cost_to_the_nearest():
    cfg = EnvConfig.preset("occluded")
    rng = np.random.default_rng(3)
    layout = random_layout(cfg, rng)
    goals = np.stack([sample_free_point(layout, rng, 0.5) for _ in range(3)])
    several = CostField(layout, goals, 0.4, aerial=False)
    singles = np.stack([CostField(layout, g, 0.4, aerial=False).costs for g in goals])
    # Reachable cells (a field fills the unreachable ones with its largest value).
    reach = (singles < singles.max(axis=(1, 2), keepdims=True)).all(0)
    assert reach.mean() > 0.5
    np.testing.assert_allclose(several.costs[reach], singles.min(0)[reach], rtol=1e-12)
    for g in goals:
        assert several(g[None])[0] < 0.5  # at a goal (interpolated over its cell)


def test_unseen_cells_are_the_cells_where_the_env_sees_no_target():
    """Cell by cell against the env's own test (range, and the camera's line of sight)."""
    rng = np.random.default_rng(0)
    for scenario in ("occluded", "paper"):
        env = make_env(EnvConfig.preset(scenario))
        env.reset(seed=1)
        layout = env.core.layouts[0]
        checked = shadowed = 0
        try:
            for _ in range(3):
                uav = sample_free_point(layout, rng, 0.5)
                ugv = np.array([layout.half - 1.0, layout.half - 1.0])
                place(env, [uav, ugv, uav])
                _, _, centres = CostField.grid(layout)
                hidden = unseen_cells(env.world_state(), centres, buffer=0.0)
                free = layout.grid_clearance(centres) >= env.config.target.radius + 0.05
                gx, gy = np.meshgrid(centres - uav[0], centres - uav[1], indexing="ij")
                near = np.hypot(gx, gy) <= env.config.uav.obs_range + 1.0
                # Mostly cells in range, where sight, not range, decides; some beyond it.
                cells = np.concatenate(
                    [
                        rng.permutation(np.argwhere(free & near))[:40],
                        rng.permutation(np.argwhere(free & ~near))[:10],
                    ]
                )
                for i, j in cells:
                    place(env, [uav, ugv, [centres[i], centres[j]]])
                    seen = bool(env.core.observe().infos[UAV]["in_view"][0])
                    assert seen == (not hidden[i, j]), (scenario, uav, centres[i], centres[j])
                    checked += 1
                    in_range = np.hypot(*(centres[[i, j]] - uav)) <= env.config.uav.obs_range
                    shadowed += bool(hidden[i, j] and in_range)
        finally:
            env.close()
        assert checked == 150
        if scenario == "occluded":  # the line of sight was tested, not only the range
            assert shadowed >= 10, shadowed
        else:
            assert shadowed == 0


def _at_step_60(target: str, seeds: range) -> list[tuple[bool, float]]:
    """Per episode, the team never moving: whether the UAV sees the target at step 60, and
    how far from the UAV the target is then."""
    env = make_env(EnvConfig.preset("occluded"), target_policy=target)
    out = []
    try:
        for seed in seeds:
            env.reset(seed=seed)
            for _ in range(60):
                _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
            p = env.world_state().positions
            out.append((bool(infos[UAV]["in_view"]), float(np.hypot(*(p[TARGET] - p[UAV])))))
    finally:
        env.close()
    return out


def test_hide_gets_out_of_a_still_uavs_sight_in_a_shadow_within_its_range():
    seeds = range(2000, 2008)  # every start is seen by the UAV (the env's spawn rule)
    hide = _at_step_60("hide", seeds)
    view = EnvConfig().uav.obs_range
    assert sum(seen for seen, _ in hide) <= 1
    # Hidden behind a block, not merely out of range (as flee and evasive end up).
    assert sum(not seen and d < view for seen, d in hide) >= 5, hide
    assert sum(seen for seen, _ in _at_step_60("random_walk", seeds)) >= 4


def test_hide_stands_still_once_hidden():
    env = make_env(EnvConfig.preset("occluded"), target_policy="hide")
    still = 0
    try:
        for seed in range(3000, 3006):
            env.reset(seed=seed)
            path, seen = [], []
            for _ in range(100):
                _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
                seen.append(bool(infos[UAV]["in_view"]))
                if env.agents:
                    path.append(env.world_state().positions[TARGET].copy())
            moved = float(np.hypot(*(path[-1] - path[-20])))
            still += moved < 0.2 and not any(seen[-20:])
    finally:
        env.close()
    assert still >= 5, still


def test_no_cover_is_searched_for_again_only_once_the_uav_moves(monkeypatch):
    from needsrl.policies import cover

    calls = []

    def nowhere_unseen(state, centres, buffer):
        calls.append(state.positions[UAV].copy())
        return np.zeros((len(centres), len(centres)), bool)

    monkeypatch.setattr(cover, "unseen_cells", nowhere_unseen)
    env = make_env(EnvConfig.preset("occluded"), target_policy="hide")
    try:
        env.reset(seed=5)
        for _ in range(10):  # the UAV still: one search, not one a step
            env.step({a: np.zeros(2, np.float32) for a in env.agents})
        assert len(calls) == 1
        for _ in range(3):  # 3.5 m/s for 0.1 s a step: past `replan` (0.5 m) every 2 steps
            env.step({a: np.array([1, 0], np.float32) for a in env.agents})
        assert len(calls) >= 2
        assert all(np.hypot(*(b - a)) >= 0.5 for a, b in pairwise(calls))
    finally:
        env.close()
