"""The global state: what a centralised critic (MAPPO-style) may read. Privileged.

PettingZoo's optional ``state()``: one flat float32 vector per world, every entry scaled
into ``[-1, 1]`` so that a critic needs no normalisation of its own:

- per robot, in ``ROBOTS`` order (uav, ugv, target): position ``x, y`` over half the arena,
  heading ``cos, sin``, and last velocity ``vx, vy`` over the robot's per-axis speed limit
  (the applied action): 6 numbers each;
- the target's destination ``x, y`` over half the arena, and the step over ``max_steps``;
- per obstacle (``n_obstacles`` of them, layout order): centre ``x, y`` over half the
  arena, side over half the arena, and height over the tallest height the config allows.

No robot observes this: the networks read their own partial maps. A trainer that feeds it
to a critic trains a centralised critic, not the paper's independent learners.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from needsrl.env import spaces as S
from needsrl.world.config import ROBOTS, EnvConfig

if TYPE_CHECKING:  # core imports the env's spaces; this module is imported by core's users
    from needsrl.env.core import TrackingCore

ROBOT_FIELDS = ("x", "y", "cos_heading", "sin_heading", "vx", "vy")
OBSTACLE_FIELDS = ("x", "y", "side", "height")


def state_size(config: EnvConfig) -> int:
    """Length of the state vector of a world of ``config``."""
    return len(ROBOTS) * len(ROBOT_FIELDS) + 3 + S.n_obstacles(config) * len(OBSTACLE_FIELDS)


def state_space(config: EnvConfig) -> spaces.Box:
    """The Box every state of ``config``'s worlds lies in."""
    n = state_size(config)
    return spaces.Box(-1.0, 1.0, (n,), np.float32)


def state_names(config: EnvConfig) -> list[str]:
    """A name per entry of the state vector, e.g. ``uav_0.x`` or ``obstacle_3.height``."""
    names = [f"{a}.{f}" for a in ROBOTS for f in ROBOT_FIELDS]
    names += ["destination.x", "destination.y", "step"]
    names += [f"obstacle_{i}.{f}" for i in range(S.n_obstacles(config)) for f in OBSTACLE_FIELDS]
    return names


def global_states(core: TrackingCore) -> np.ndarray:
    """``[num_envs, state_size]`` float32: every world's state (see the module doc)."""
    cfg = core.config
    half = cfg.arena_size / 2
    tallest = max(cfg.tall_obstacle_height[1], cfg.low_obstacle_height[1])
    b = core.num_envs
    robots = np.concatenate(
        [
            core.pos / half,
            np.cos(core.heading)[..., None],
            np.sin(core.heading)[..., None],
            np.clip(core.last_action, -1.0, 1.0),
        ],
        axis=-1,
    ).reshape(b, -1)
    extra = np.concatenate([core.destination / half, (core.steps / cfg.max_steps)[:, None]], axis=1)
    obstacles = np.zeros((b, S.n_obstacles(cfg), len(OBSTACLE_FIELDS)))
    for w, layout in enumerate(core.layouts):
        if layout is None:
            continue
        o = layout.obstacles
        obstacles[w, : len(o)] = np.stack(
            [o[:, 0] / half, o[:, 1] / half, o[:, 2] / half, o[:, 3] / tallest], axis=1
        )
    out = np.concatenate([robots, extra, obstacles.reshape(b, -1)], axis=1)
    return out.astype(np.float32)
