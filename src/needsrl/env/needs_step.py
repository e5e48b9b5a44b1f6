"""One step's ERG needs, shares and rewards of all robots in a batch of worlds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from needsrl.needs import erg
from needsrl.world.config import EnvConfig

CONTACT_GAP = 0.01
"""A robot whose clearance to a hazard is at most this (metres) is reported in contact."""


@dataclass(frozen=True)
class NeedsStep:
    """Needs of (UAV, UGV, target) in ``ROBOTS`` order, for ``B`` worlds."""

    needs: np.ndarray
    """``[B, 3, 3]`` raw (N_E, N_R, N_G) per robot."""
    shares: np.ndarray
    """``[B, 3, 3]`` need shares per robot (rows sum to 1)."""
    rewards: np.ndarray
    """``[B, 3]`` rewards: Eq. 6 for UAV and UGV, Eq. 7 for the target."""
    in_contact: np.ndarray
    """``[B, 3]`` bool: the robot touches a hazard (clearance <= CONTACT_GAP)."""


class NeedsModel:
    """Eqs. 1-7 over a batch; the per-robot constants are prepared once."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        robots = (config.uav, config.ugv, config.target)
        self.radii = np.array([r.radius for r in robots])
        self.weights = np.array([r.need_weights for r in robots])
        self.team_range = np.array([config.uav.obs_range, config.ugv.obs_range])
        self.team_best = np.array([config.uav.best_distance, config.ugv.best_distance])
        # The other ground robot is a hazard for UGV and target, never for the UAV overhead.
        self.robot_hazard = np.array([False, True, True])

    def clearances(self, box_distance: np.ndarray, hits: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """``[B, 3, M + 1]`` gap from each robot's surface to each hazard (Eq. 1's dist).

        ``box_distance [B, 3, M]``: centre-to-box distances to obstacles and wall slabs;
        ``hits [B, 3, M]``: which boxes a robot can hit (the UAV flies over low ones).
        The last column is the other ground robot. A hazard a robot cannot hit has an
        infinite gap.
        """
        boxes = np.where(hits, box_distance - self.radii[:, None], np.inf)
        d = pos[:, 1] - pos[:, 2]
        gap = np.sqrt((d * d).sum(-1)) - self.radii[1] - self.radii[2]  # [B]
        robot = np.where(self.robot_hazard, gap[:, None], np.inf)  # [B, 3]
        return np.concatenate([boxes, robot[..., None]], axis=2)

    def __call__(
        self,
        clearances: np.ndarray,
        team_distance: np.ndarray,
        target_distance: np.ndarray,
        in_view: np.ndarray,
        destination_distance: np.ndarray,
        target_sees: np.ndarray | None = None,
    ) -> NeedsStep:
        """Needs, shares and rewards from the step's geometry.

        ``clearances [B, 3, H]``; ``team_distance [B]`` UAV-UGV; ``target_distance [B, 2]``
        UAV-target and UGV-target; ``in_view [B, 2]`` whether each sees the target;
        ``destination_distance [B]`` target-destination. ``target_sees [B, 2]``, whether
        the target sees UAV and UGV, is used with ``target_needs: sensed``: each pursuer's
        Eq. 4 term then comes from the target's own view instead of the pursuer's.
        """
        cfg = self.config
        b = len(team_distance)
        growth = erg.team_growth_need(target_distance, in_view, self.team_range, self.team_best)
        needs = np.empty((b, 3, 3))
        needs[:, :, 0] = erg.existence_need(clearances, cfg.collision_distance)
        needs[:, :2, 1] = erg.team_relatedness_need(
            team_distance, cfg.comm_range, cfg.safety_distance
        )[:, None]
        needs[:, :2, 2] = growth
        if cfg.target_needs == "sensed":
            assert target_sees is not None, "target_needs: sensed needs the target's view"
            sensed = erg.team_growth_need(
                target_distance, target_sees, self.team_range, self.team_best
            )
            needs[:, 2, 1] = erg.target_relatedness_need(sensed)
        else:
            needs[:, 2, 1] = erg.target_relatedness_need(growth)
        needs[:, 2, 2] = erg.target_growth_need(destination_distance, cfg.goal_scale)
        deficits = np.concatenate(
            [
                erg.team_deficits(needs[:, :2], cfg.safety_distance),
                erg.target_deficits(needs[:, 2:]),
            ],
            axis=1,
        )
        shares = erg.need_shares(deficits, self.weights, cfg.share_floor)
        rewards = erg.needs_reward(needs, self.weights)
        # Eq. 7: the target's reward also carries the negated team total (or, with
        # target_zero_sum: tracking, only the team's growth terms; with none, nothing).
        team_total = erg.zero_sum_term(
            rewards[:, :2], needs[:, :2], self.weights[:2], cfg.target_zero_sum
        )
        rewards[:, 2] = erg.target_reward(team_total, needs[:, 2], self.weights[2])
        return NeedsStep(
            needs=needs,
            shares=shares,
            rewards=rewards,
            in_contact=clearances.min(-1) <= CONTACT_GAP,
        )
