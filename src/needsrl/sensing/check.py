"""Cross-check of the NumPy semantic maps against Bullet's own ray casts (``rayTestBatch``).

For each map cell a vertical ray from above the walls finds what stands there (its hit
height tells low from tall); for a front view, a horizontal ray at sensor height from the
robot to the cell (stopping half a cell short, as the maps do) tells whether the cell is
hidden. Robots are removed from the Bullet world first: the check is about terrain.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from needsrl.configs import check
from needsrl.env.core import TrackingCore
from needsrl.sensing.maps import FREE, LOW_OBSTACLE, TALL_OBSTACLE, UNKNOWN, MapSensor
from needsrl.world.config import ROBOTS, EnvConfig
from needsrl.world.layout import sample_free_point


def bullet_terrain(
    core: TrackingCore, b: int, sensor: MapSensor, position: np.ndarray, heading: float
) -> np.ndarray:
    """Category codes ``[H, W]`` of ``sensor``'s view at a pose, from Bullet rays only."""
    cfg = core.config
    world = core.physics[b]
    centres = sensor.cell_centres(position, heading).reshape(-1, 2)
    top = cfg.wall_height + 1.0
    starts = np.column_stack([centres, np.full(len(centres), top)])
    ends = np.column_stack([centres, np.full(len(centres), -0.1)])
    codes = np.full(len(centres), FREE, dtype=np.uint8)
    for k, hit in enumerate(world.ray_test(starts, ends)):
        if hit[0] >= 0:
            codes[k] = TALL_OBSTACLE if hit[3][2] > cfg.flight_altitude else LOW_OBSTACLE
    # Range and field of view: the sensor's geometry, recomputed here from first principles.
    d = centres - position
    dist = np.hypot(d[:, 0], d[:, 1])
    seen = dist <= sensor.obs_range + 1e-9
    if not sensor.top_down:
        bearing = (np.arctan2(d[:, 1], d[:, 0]) - heading + np.pi) % (2 * np.pi) - np.pi
        fov = math.radians(sensor.fov_deg)
        seen &= (np.abs(bearing) <= fov / 2 + 1e-9) | (dist < 1e-9)
        z = 0.3
        keep = np.maximum(dist - sensor.cell / 2, 0.0) / np.maximum(dist, 1e-9)
        ray_end = position + d * keep[:, None]
        hits = world.ray_test(
            np.column_stack([np.tile(position, (len(d), 1)), np.full(len(d), z)]),
            np.column_stack([ray_end, np.full(len(d), z)]),
        )
        seen &= np.array([h[0] < 0 for h in hits])
    codes[~seen] = UNKNOWN
    return codes.reshape(sensor.shape)


def map_agreement(config: EnvConfig, layouts: int = 10, poses: int = 20, seed: int = 0) -> dict:
    """Fraction of map cells where NumPy maps and Bullet rays agree, per robot.

    Random layouts from ``seed``; in each, ``poses`` random free poses per robot.
    """
    # Zero cells would divide by zero below; the CLI passes --layouts and --poses here.
    for name, value in (("layouts", layouts), ("poses", poses)):
        check(
            isinstance(value, int) and not isinstance(value, bool) and value >= 1,
            f"{name} (--{name})",
            "an integer >= 1",
            value,
        )
    core = TrackingCore(config, 1)
    rng = np.random.default_rng(seed)
    agree = {a: 0 for a in ROBOTS}
    total = {a: 0 for a in ROBOTS}
    try:
        for k in range(layouts):
            core.reset(0, seed + k)
            world = core.physics[0]
            for body in world.robot_ids.values():
                p.removeBody(body, physicsClientId=world.client)
            world.robot_ids = {}  # the next reset rebuilds the client
            for a in ROBOTS:
                sensor = core.sensors[a]
                for _ in range(poses):
                    pos = sample_free_point(core.layouts[0], rng, config.robot(a).radius)
                    heading = float(rng.uniform(-np.pi, np.pi)) if not sensor.top_down else 0.0
                    ours = sensor.terrain(core.lo[0], core.hi[0], core.box_codes[0], pos, heading)
                    ref = bullet_terrain(core, 0, sensor, pos, heading)
                    agree[a] += int((ours == ref).sum())
                    total[a] += ours.size
    finally:
        core.close()
    return {a: agree[a] / total[a] for a in ROBOTS} | {"cells": sum(total.values())}
