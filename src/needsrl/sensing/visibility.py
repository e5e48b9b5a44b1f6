"""Exact line-of-sight between robots: who sees whom (tracking, maps, Eq. 3's view test)."""

from __future__ import annotations

import numpy as np

from needsrl.world.config import RobotConfig
from needsrl.world.geometry import segment_hits_box
from needsrl.world.layout import Layout


def can_see(
    layout: Layout,
    robot: RobotConfig,
    top_down: bool,
    position: np.ndarray,
    heading: float,
    point: np.ndarray,
) -> bool:
    """Whether a robot at ``position`` sees a ground robot at ``point``.

    Top-down (UAV): within ``obs_range`` horizontally; looking down, nothing occludes.
    Front view (UGV, target): within ``obs_range``, inside the field of view around
    ``heading``, and no obstacle (low or tall) crosses the line between the two.
    """
    delta = point - position
    dist = float(np.hypot(*delta))
    if dist > robot.obs_range:
        return False
    if top_down:
        return True
    if dist > 1e-9:
        bearing = np.arctan2(delta[1], delta[0]) - heading
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        if abs(bearing) > np.radians(robot.fov_deg) / 2:
            return False
    if len(layout.obstacles) == 0:
        return True
    return not bool(segment_hits_box(position, point, layout.lo, layout.hi).any())
