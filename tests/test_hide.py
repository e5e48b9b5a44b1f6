"""The held-out ``hide`` target: its cover is the env's own sight, and it does hide."""

from __future__ import annotations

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
        checked = unseen = 0
        try:
            for _ in range(3):
                uav = sample_free_point(layout, rng, 0.5)
                ugv = np.array([layout.half - 1.0, layout.half - 1.0])
                place(env, [uav, ugv, uav])
                _, _, centres = CostField.grid(layout)
                hidden = unseen_cells(env.world_state(), centres, buffer=0.0)
                free = layout.grid_clearance(centres) >= env.config.target.radius + 0.05
                cells = np.argwhere(free)
                for i, j in cells[rng.choice(len(cells), 40, replace=False)]:
                    place(env, [uav, ugv, [centres[i], centres[j]]])
                    seen = bool(env.core.observe().infos[UAV]["in_view"][0])
                    assert seen == (not hidden[i, j]), (scenario, uav, centres[i], centres[j])
                    checked, unseen = checked + 1, unseen + int(hidden[i, j])
        finally:
            env.close()
        assert checked == 120 and 0 < unseen < checked  # both kinds of cell were checked


def _seen_while_the_team_stands_still(target: str, seeds: range) -> list[bool]:
    """Per episode: whether the UAV sees the target at step 60, the team never moving."""
    env = make_env(EnvConfig.preset("occluded"), target_policy=target)
    seen = []
    try:
        for seed in seeds:
            env.reset(seed=seed)
            for _ in range(60):
                _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
            seen.append(bool(infos[UAV]["in_view"]))
    finally:
        env.close()
    return seen


def test_hide_gets_out_of_a_still_uavs_sight_and_a_random_walk_does_not():
    seeds = range(2000, 2008)  # every start is seen by the UAV (the env's spawn rule)
    assert sum(_seen_while_the_team_stands_still("hide", seeds)) <= 1
    assert sum(_seen_while_the_team_stands_still("random_walk", seeds)) >= 4


def test_hide_stands_still_once_hidden():
    env = make_env(EnvConfig.preset("occluded"), target_policy="hide")
    still = 0
    try:
        for seed in range(3000, 3006):
            env.reset(seed=seed)
            path = []
            for _ in range(100):
                env.step({a: np.zeros(2, np.float32) for a in env.agents})
                if env.agents:
                    path.append(env.world_state().positions[TARGET].copy())
            still += float(np.hypot(*(path[-1] - path[-20]))) < 0.2
    finally:
        env.close()
    assert still >= 5, still
