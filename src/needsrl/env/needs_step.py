"""One step's ERG needs, shares and rewards of all three robots, from positions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from needsrl.needs import erg
from needsrl.world.config import EnvConfig
from needsrl.world.geometry import point_box_distance, wall_distance
from needsrl.world.layout import Layout


@dataclass(frozen=True)
class NeedsStep:
    """Needs of (UAV, UGV, target) in ``ROBOTS`` order."""

    needs: np.ndarray
    """``[3, 3]`` raw (N_E, N_R, N_G) per robot."""
    shares: np.ndarray
    """``[3, 3]`` need shares per robot (rows sum to 1)."""
    rewards: np.ndarray
    """``[3]`` rewards: Eq. 6 for UAV and UGV, Eq. 7 for the target."""
    in_view: np.ndarray
    """``[2]`` bool: the target is in the UAV's / UGV's view."""
    tracked: bool
    """The target is in view of at least one team robot."""
    comm_link: bool
    """UAV and UGV are within comm_range (they exchange maps and needs)."""


def hazard_clearances(config: EnvConfig, layout: Layout, positions: np.ndarray) -> list[np.ndarray]:
    """Gap from each robot's surface to every hazard it can hit (Eq. 1's ``dist``).

    UAV: walls and tall obstacles (it flies over low ones and above the ground robots).
    UGV and target: walls, every obstacle, and each other.
    """
    half = layout.half
    radii = np.array([config.uav.radius, config.ugv.radius, config.target.radius])
    walls = wall_distance(positions, half) - radii[:, None]  # [3, 4]
    if len(layout.obstacles):
        boxes = point_box_distance(positions, layout.lo, layout.hi) - radii[:, None]  # [3, N]
    else:
        boxes = np.zeros((3, 0))
    ground_gap = np.hypot(*(positions[1] - positions[2])) - radii[1] - radii[2]
    return [
        np.concatenate([walls[0], boxes[0][layout.tall]]),
        np.concatenate([walls[1], boxes[1], [ground_gap]]),
        np.concatenate([walls[2], boxes[2], [ground_gap]]),
    ]


def compute_needs(
    config: EnvConfig,
    layout: Layout,
    positions: np.ndarray,
    destination: np.ndarray,
    in_view: tuple[bool, bool],
) -> NeedsStep:
    """Eqs. 1-7 for one step; ``positions [3, 2]`` in ``ROBOTS`` order."""
    uav, ugv, target = config.uav, config.ugv, config.target
    existence = np.array(
        [erg.existence_need(c, config.collision_distance) for c in hazard_clearances(config, layout, positions)]
    )
    team_d = float(np.hypot(*(positions[0] - positions[1])))
    relatedness = erg.team_relatedness_need(team_d, config.comm_range, config.safety_distance)
    to_target = np.hypot(*(positions[:2] - positions[2]).T)
    growth_a = erg.team_growth_need(to_target[0], in_view[0], uav.obs_range, uav.best_distance)
    growth_g = erg.team_growth_need(to_target[1], in_view[1], ugv.obs_range, ugv.best_distance)
    target_r = erg.target_relatedness_need(np.array([growth_a, growth_g]))
    target_g = erg.target_growth_need(np.hypot(*(destination - positions[2])), config.goal_scale)
    needs = np.array(
        [
            [existence[0], relatedness, growth_a],
            [existence[1], relatedness, growth_g],
            [existence[2], target_r, target_g],
        ]
    )
    weights = np.array([uav.need_weights, ugv.need_weights, target.need_weights])
    shares = np.concatenate(
        [
            erg.need_shares(erg.team_deficits(needs[:2], config.safety_distance), weights[:2], config.share_floor),
            erg.need_shares(erg.target_deficits(needs[2:]), weights[2:], config.share_floor),
        ]
    )
    team_rewards = erg.needs_reward(needs[:2], weights[:2])
    rewards = np.append(team_rewards, erg.target_reward(team_rewards.sum(), needs[2], weights[2]))
    return NeedsStep(
        needs=needs,
        shares=shares,
        rewards=rewards,
        in_view=np.array(in_view),
        tracked=bool(in_view[0] or in_view[1]),
        comm_link=team_d < config.comm_range,
    )
