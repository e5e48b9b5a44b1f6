"""Observation and action spaces of each robot, and the layout of their vector features."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from needsrl.sensing.maps import N_CHANNELS, MapSensor
from needsrl.world.config import TARGET, UAV, UGV, EnvConfig

TEAM_VECTOR = (
    "x", "y", "last_vx", "last_vy", "heading_cos", "heading_sin",
    "target_in_view", "target_heading_cos", "target_heading_sin",
    "target_dx", "target_dy",
)  # fmt: skip
"""Features of a team robot's ``"vector"``: own position / (arena/2), last action, heading,
and, while the target is in this robot's view (zeros otherwise), its orientation and its
offset in world axes (the action's frame) divided by obs_range."""
TARGET_VECTOR = (
    "x", "y", "last_vx", "last_vy", "heading_cos", "heading_sin",
    "pursuer_in_view", "destination_dx", "destination_dy", "destination_distance",
)  # fmt: skip
"""Features of the target's ``"vector"``: as the team's, then whether it sees the UGV and
its destination's offset in world axes (the action's frame) and distance, / ``goal_scale``."""
PURSUERS_VECTOR = ("uav_dx", "uav_dy", "ugv_dx", "ugv_dy")
"""Appended to the target's ``"vector"`` with ``EnvConfig.target_knows_pursuers`` (a
privileged measuring tool): each team robot's offset from it in world axes / comm_range,
clipped to [-1, 1]."""
SHARED_SIGHTING = ("mate_sees_target", "shared_target_dx", "shared_target_dy")
"""Appended to a team robot's ``"vector"`` with ``EnvConfig.share_sighting``: 1 while the
linked teammate sees the target, and the target's offset from this robot by the teammate's
sighting (the teammate's offset plus its sighting) in world axes / (comm_range + the
longer of the UAV's and the UGV's obs_range), farther than any sighting over the link can
be; zeros otherwise."""
OWN_NEEDS = ("N_E", "N_R", "N_G", "share_E", "share_R", "share_G")
"""``"own_needs"``: the robot's raw ERG needs (Eqs. 1-5) and its need shares."""
COMM = (
    "link", "mate_N_E", "mate_N_R", "mate_N_G", "mate_share_E", "mate_share_R", "mate_share_G",
    "mate_dx", "mate_dy", "mate_heading_cos", "mate_heading_sin",
)  # fmt: skip
"""``"comm"`` (team only): 1 while UAV and UGV are within comm_range, the teammate's own
needs, and its pose (offset from this robot in world axes / comm_range, and heading), which
registers ``"comm_map"`` (the teammate's map, in the teammate's frame); all zeros out of range."""


MATES = {UAV: UGV, UGV: UAV, TARGET: None}
"""Each robot's teammate (the target has none)."""


def make_sensors(config: EnvConfig) -> dict[str, MapSensor]:
    """The semantic camera of each robot: the UAV looks down, the others ahead.

    In the occluded scenario the UAV's camera sits at its flight altitude and a free cell
    is sighted at a robot's centre height (the target's radius).
    """
    occlusion = (config.flight_altitude, config.target.radius) if config.occluded else None
    return {
        UAV: MapSensor(config.uav, top_down=True, occlusion=occlusion),
        UGV: MapSensor(config.ugv, top_down=False),
        TARGET: MapSensor(config.target, top_down=False),
    }


def observation_spaces(config: EnvConfig, agents: list[str]) -> dict[str, spaces.Dict]:
    """Each agent's observation space, from the config alone (no world is built)."""
    sensors = make_sensors(config)
    return {a: observation_space(config, a, sensors, MATES[a]) for a in agents}


def n_obstacles(config: EnvConfig) -> int:
    """Obstacles in every layout of ``config`` (the fixed layout's, or n_obstacles)."""
    return len(config.layout) if config.layout is not None else config.n_obstacles


def max_hazards(config: EnvConfig) -> int:
    """Most hazards one robot can count in Eq. 1: 4 walls, every obstacle, one robot."""
    return 4 + n_obstacles(config) + 1


def needs_bounds(config: EnvConfig, agent: str) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of ``OWN_NEEDS`` for ``agent``."""
    relatedness = (-2.0, 2.0) if agent == TARGET else (0.0, 1.0 / config.safety_distance)
    low = np.array([-max_hazards(config), relatedness[0], -1, 0, 0, 0], np.float32)
    high = np.array([0, relatedness[1], 1, 1, 1, 1], np.float32)
    return low, high


def map_space(sensor: MapSensor) -> spaces.Box:
    return spaces.Box(0, 1, (N_CHANNELS, *sensor.shape), np.uint8)


def observation_space(
    config: EnvConfig, agent: str, sensors: dict[str, MapSensor], mate: str | None
) -> spaces.Dict:
    """The ``Dict`` observation space of ``agent``; ``mate`` is its teammate, if any."""
    own_low, own_high = needs_bounds(config, agent)
    if agent == TARGET:
        reach = config.arena_size * math.sqrt(2) / config.goal_scale
        low = np.array([-1] * 6 + [0, -reach, -reach, 0], np.float32)
        high = np.array([1] * 7 + [reach, reach, reach], np.float32)
        if config.target_knows_pursuers:
            low = np.concatenate([low, -np.ones(len(PURSUERS_VECTOR), np.float32)])
            high = np.concatenate([high, np.ones(len(PURSUERS_VECTOR), np.float32)])
    else:
        low = np.array([-1] * 6 + [0, -1, -1, -1, -1], np.float32)
        high = np.ones(len(TEAM_VECTOR), np.float32)
        if config.share_sighting:
            low = np.concatenate([low, np.array([0, -1, -1], np.float32)])
            high = np.concatenate([high, np.ones(len(SHARED_SIGHTING), np.float32)])
    parts: dict[str, spaces.Space] = {
        "map": map_space(sensors[agent]),
        "vector": spaces.Box(low, high, dtype=np.float32),
        "own_needs": spaces.Box(own_low, own_high, dtype=np.float32),
    }
    if mate is not None:
        mate_low, mate_high = needs_bounds(config, mate)
        parts["comm_map"] = map_space(sensors[mate])
        pose = np.ones(4, np.float32)  # offset / comm_range and heading: within [-1, 1]
        parts["comm"] = spaces.Box(
            np.concatenate([[0], np.minimum(mate_low, 0), -pose]).astype(np.float32),
            np.concatenate([[1], np.maximum(mate_high, 0), pose]).astype(np.float32),
            dtype=np.float32,
        )
    return spaces.Dict(parts)


def action_space() -> spaces.Box:
    """``Box(-1, 1, (2,))``: planar velocity as a fraction of the per-axis speed limit."""
    return spaces.Box(-1.0, 1.0, (2,), np.float32)
