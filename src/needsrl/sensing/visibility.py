"""Exact line-of-sight between robots: who sees whom (tracking, maps, Eq. 3's view test)."""

from __future__ import annotations

import math

import numpy as np

from needsrl.world.config import RobotConfig
from needsrl.world.geometry import segment_hits_box


def can_see(
    robot: RobotConfig,
    top_down: bool,
    position: np.ndarray,
    heading: float,
    point: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> bool:
    """Whether a robot at ``position`` sees a ground robot at ``point``.

    Top-down (UAV): within ``obs_range`` horizontally; looking down, nothing occludes.
    Front view (UGV, target): within ``obs_range``, inside the field of view around
    ``heading``, and none of the boxes ``lo/hi [M, 2]`` (obstacles, low or tall, near the
    robot) crosses the line between the two.
    """
    dx, dy = float(point[0] - position[0]), float(point[1] - position[1])
    dist = math.hypot(dx, dy)
    if dist > robot.obs_range:
        return False
    if top_down:
        return True
    if dist > 1e-9:
        bearing = (math.atan2(dy, dx) - heading + math.pi) % (2 * math.pi) - math.pi
        if abs(bearing) > math.radians(robot.fov_deg) / 2:
            return False
    if len(lo) == 0:
        return True
    return not bool(segment_hits_box(position, point, lo, hi).any())
