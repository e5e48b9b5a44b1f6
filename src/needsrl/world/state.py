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
    target_in_view: bool = True
    """Whether a team robot saw the target at this state (the env's ``tracked``): what a
    scripted team limited to the team's own sight may read of the target."""
