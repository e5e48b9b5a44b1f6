"""A read-only snapshot of the world, the input of scripted policies and the renderer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from needsrl.world.config import EnvConfig
from needsrl.world.layout import Layout


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields, not objects
class WorldState:
    """Full (privileged) state after a step; arrays are copies the caller may keep."""

    config: EnvConfig
    """The env's configuration."""
    layout: Layout
    """Arena and obstacles."""
    positions: dict[str, np.ndarray]
    """Planar position ``(x, y)`` of each robot in metres."""
    headings: dict[str, float]
    """Heading of each robot in radians (ground robots face their direction of motion)."""
    velocities: dict[str, np.ndarray]
    """Commanded planar velocity of each robot in m/s over the last step."""
    destination: np.ndarray
    """The target's destination ``(x, y)``."""
    step: int
    """Decision steps taken in this episode."""
    sees_target: dict[str, bool]
    """Per team robot, whether its own camera sees the target at this state."""
    comm_link: bool
    """Whether the team robots are within ``comm_range`` and share what they see."""

    def team_robot_knows_target(self, agent: str) -> bool:
        """What a team robot's observation holds: it sees the target, or its mate does and
        the two are linked (the mate's map comes over the link)."""
        mate = next(a for a in self.sees_target if a != agent)
        return self.sees_target[agent] or (self.comm_link and self.sees_target[mate])
