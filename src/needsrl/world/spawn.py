"""Where an episode starts: the robots' start points and the target's destination."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from needsrl.configs import InputError
from needsrl.world.config import EnvConfig
from needsrl.world.layout import Layout, sample_free_point

SPAWN_TRIES = 1000
"""Rejection-sampling tries per draw (100 used to fall through silently with overlaps)."""


def sample_starts(
    cfg: EnvConfig,
    layout: Layout,
    rng: np.random.Generator,
    seen: Callable[[np.ndarray, np.ndarray], bool],
) -> tuple[np.ndarray, np.ndarray]:
    """``(starts [3, 2] in ROBOTS order, destination [2])``; InputError when none is found.

    Rejection sampling. EnvConfig refuses ranges that rarely succeed (at least 5% of
    draws start the UGV and the target apart, and a destination arena_size / 2 away
    exists from every start), so only a crowded layout runs out of the tries.
    ``seen(uav, target)`` tells whether the UAV's camera sees a target there: the target
    starts inside the UAV's view (Table 1's 10 m), which with occlusion includes the line
    of sight, or an episode could be lost before its first step.
    """
    margin = cfg.ugv.radius + cfg.collision_distance
    blocked: InputError | None = None
    for _ in range(SPAWN_TRIES):
        uav = sample_free_point(layout, rng, margin)
        try:  # the UGV's ring first, then the target's (the order of the draws)
            ugv = sample_free_point(
                layout, rng, margin, uav, cfg.team_spawn_distance, field="team_spawn_distance"
            )
            target = sample_free_point(
                layout, rng, margin, uav, cfg.target_spawn_distance, field="target_spawn_distance"
            )
        except InputError as err:
            blocked = err
            continue  # this UAV start's rings are blocked: try another start
        if math.hypot(*(target - ugv)) >= 2 * margin and seen(uav, target):
            break
    else:
        raise InputError(
            f"team_spawn_distance / target_spawn_distance: no start in {SPAWN_TRIES} tries "
            f"puts the UGV and the target in free space {2 * margin:g} m (2 * (ugv.radius + "
            "collision_distance)) apart, the target in the UAV's sight; allowed: wider spawn "
            "ranges, or a layout / n_obstacles with more free space"
        ) from blocked
    for _ in range(SPAWN_TRIES):
        dest = sample_free_point(layout, rng, margin)
        if math.hypot(*(dest - target)) >= cfg.destination_min_distance:
            break
    else:
        raise InputError(
            f"destination_min_distance: got {cfg.destination_min_distance!r}, but no free "
            f"point that far from the target's start {np.round(target, 2).tolist()} was "
            f"found in {SPAWN_TRIES} tries; allowed: a smaller distance, or a layout / "
            "n_obstacles with free space that far apart"
        )
    return np.stack([uav, ugv, target]), dest
