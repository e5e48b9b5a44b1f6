"""Cross-check of the NumPy semantic maps against Bullet's own ray casts (``rayTestBatch``).

For each map cell a vertical ray from above the walls finds what stands there (its hit
height tells low from tall); for a front view, a horizontal ray at sensor height from the
robot to the cell (stopping half a cell short, as the maps do) tells whether the cell is
hidden. For the occluded top-down view, a ray from the camera to each cell's sight point
(its height from the vertical ray's own hit, not from the layout) tells whether the cell is
hidden. Robots are removed from the Bullet world first: the check is about terrain.
"""

from __future__ import annotations

import math

import numpy as np

from needsrl.configs import check
from needsrl.env.core import TrackingCore
from needsrl.env.spaces import make_sensors
from needsrl.sensing.maps import (
    FREE,
    LOW_OBSTACLE,
    SIGHT_LIFT,
    TALL_OBSTACLE,
    UNKNOWN,
    MapSensor,
    terrain_boxes,
    terrain_heights,
)
from needsrl.world.bullet import p
from needsrl.world.config import ROBOTS, UAV, EnvConfig
from needsrl.world.layout import random_layout, sample_free_point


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
    top = np.zeros(len(centres))  # height of what stands on each cell (0: free ground)
    for k, hit in enumerate(world.ray_test(starts, ends)):
        if hit[0] >= 0:
            top[k] = hit[3][2]
            codes[k] = TALL_OBSTACLE if hit[3][2] > cfg.flight_altitude else LOW_OBSTACLE
    # Range and field of view: the sensor's geometry, recomputed here from first principles.
    d = centres - position
    dist = np.hypot(d[:, 0], d[:, 1])
    seen = dist <= sensor.obs_range + 1e-9
    keep = np.maximum(dist - sensor.cell / 2, 0.0) / np.maximum(dist, 1e-9)
    ray_end = position + d * keep[:, None]
    if sensor.occlusion is not None:
        camera_z, ground_z = sensor.occlusion
        z = np.where(codes != FREE, np.minimum(top + SIGHT_LIFT, camera_z), ground_z)
        eye = np.tile([*position, camera_z], (len(d), 1))
        hits = world.ray_test(eye, np.column_stack([ray_end, z]))
        seen &= np.array([h[0] < 0 for h in hits])
    if not sensor.top_down:
        bearing = (np.arctan2(d[:, 1], d[:, 0]) - heading + np.pi) % (2 * np.pi) - np.pi
        fov = math.radians(sensor.fov_deg)
        seen &= (np.abs(bearing) <= fov / 2 + 1e-9) | (dist < 1e-9)
        z = 0.3
        hits = world.ray_test(
            np.column_stack([np.tile(position, (len(d), 1)), np.full(len(d), z)]),
            np.column_stack([ray_end, np.full(len(d), z)]),
        )
        seen &= np.array([h[0] < 0 for h in hits])
    codes[~seen] = UNKNOWN
    return codes.reshape(sensor.shape)


def map_agreement(config: EnvConfig, layouts: int = 10, poses: int = 20, seed: int = 0) -> dict:
    """Fraction of map cells where NumPy maps and Bullet rays agree, per robot.

    Random layouts from ``seed``; in each, ``poses`` random free poses per robot. The
    sensors are those of ``config`` (its scenario: occluded or not).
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
                    ours = sensor.terrain(
                        core.lo[0], core.hi[0], core.box_codes[0], pos, heading, core.heights[0]
                    )
                    ref = bullet_terrain(core, 0, sensor, pos, heading)
                    agree[a] += int((ours == ref).sum())
                    total[a] += ours.size
    finally:
        core.close()
    return {a: agree[a] / total[a] for a in ROBOTS} | {"cells": sum(total.values())}


def hidden_share(config: EnvConfig, layouts: int = 20, poses: int = 25, seed: int = 0) -> dict:
    """How much of the UAV's in-range view its map marks unknown, averaged over views.

    ``cells``: share of all in-range cells; ``free``: share of the in-range free cells (the
    ground a robot could hide on). Random layouts of ``config`` from ``seed``, ``poses``
    free UAV positions in each; the paper scenario hides nothing (both 0).
    """
    uav = make_sensors(config)[UAV]
    plain = MapSensor(config.uav, top_down=True)  # the same view with nothing hidden
    rng = np.random.default_rng(seed)
    hidden = free_hidden = cells = free = 0
    for _ in range(layouts):
        layout = random_layout(config, rng)
        lo, hi, codes = terrain_boxes(layout, config.uav.obs_range + 2.0)
        heights = terrain_heights(layout, config.wall_height)
        pos = np.stack([sample_free_point(layout, rng, config.uav.radius) for _ in range(poses)])
        boxes = [np.repeat(x[None], poses, 0) for x in (lo, hi, codes)]
        near, zero = np.ones((poses, len(lo)), bool), np.zeros(poses)
        tops = np.repeat(heights[None], poses, 0)
        seen = uav.terrain_batch(*boxes, near, pos, zero, tops).reshape(poses, -1)
        truth = plain.terrain_batch(*boxes, near, pos, zero).reshape(poses, -1)
        seen, truth = seen[:, uav.cell_index], truth[:, uav.cell_index]
        hidden += int((seen == UNKNOWN).sum())
        free_hidden += int(((seen == UNKNOWN) & (truth == FREE)).sum())
        cells, free = cells + seen.size, free + int((truth == FREE).sum())
    return {"cells": hidden / cells, "free": free_hidden / max(free, 1)}
