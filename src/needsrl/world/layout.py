"""Obstacle layouts: static axis-aligned squares of varying heights on a jittered grid."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from needsrl.configs import InputError
from needsrl.world.config import EnvConfig
from needsrl.world.geometry import point_box_distance, wall_distance


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields, not objects
class Layout:
    """The static world: arena and obstacles, with cached box corners."""

    arena_size: float
    """Side of the square arena in metres (centred on the origin)."""
    obstacles: np.ndarray
    """``[N, 4]`` float64 rows of (x, y, side, height)."""
    flight_altitude: float
    """UAV altitude; obstacles taller than it are 'tall' and stop the UAV."""

    @property
    def half(self) -> float:
        return self.arena_size / 2

    @cached_property
    def lo(self) -> np.ndarray:
        return self.obstacles[:, :2] - self.obstacles[:, 2:3] / 2

    @cached_property
    def hi(self) -> np.ndarray:
        return self.obstacles[:, :2] + self.obstacles[:, 2:3] / 2

    @cached_property
    def tall(self) -> np.ndarray:
        """``[N]`` bool: obstacles that reach the UAV's flight band."""
        return self.obstacles[:, 3] > self.flight_altitude

    def boxes(self, aerial: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Corners ``lo, hi`` (``[M, 2]`` each) of the obstacles of one layer: every obstacle
        for a ground robot, only the tall ones (``aerial=True``) for the UAV."""
        if not aerial:
            return self.lo, self.hi
        return self.lo[self.tall], self.hi[self.tall]

    def clearance(self, points: np.ndarray, aerial: bool = False) -> np.ndarray:
        """Distance from points ``[..., 2]`` to the nearest wall or obstacle of their layer.

        ``aerial=True`` ignores obstacles lower than the flight altitude.
        """
        d = wall_distance(points, self.half).min(-1)
        lo, hi = self.boxes(aerial)
        if len(lo):
            d = np.minimum(d, point_box_distance(points, lo, hi).min(-1))
        return d

    def grid_clearance(self, centres: np.ndarray, aerial: bool = False) -> np.ndarray:
        """:meth:`clearance` at every grid point ``(centres[i], centres[j])``: ``[n, n]``.

        The same distances, found per axis first: a box's x and y gaps depend on one
        coordinate each, which makes the grid's cost that of its rows plus its columns.
        """
        c = np.asarray(centres, dtype=np.float64)
        edge = np.minimum(c + self.half, self.half - c)
        d = np.minimum(edge[:, None], edge[None, :])
        lo, hi = self.boxes(aerial)
        if len(lo):
            gap_x = np.maximum(np.maximum(lo[:, 0] - c[:, None], c[:, None] - hi[:, 0]), 0.0)
            gap_y = np.maximum(np.maximum(lo[:, 1] - c[:, None], c[:, None] - hi[:, 1]), 0.0)
            squared = (gap_x * gap_x)[:, None, :] + (gap_y * gap_y)[None, :, :]  # [n, n, N]
            d = np.minimum(d, np.sqrt(squared.min(-1)))
        return d


def random_layout(config: EnvConfig, rng: np.random.Generator) -> Layout:
    """Draw a layout: one obstacle per cell of a jittered grid (cells chosen at random)."""
    n = config.n_obstacles
    if n == 0:
        return Layout(config.arena_size, np.zeros((0, 4)), config.flight_altitude)
    per_row = math.ceil(math.sqrt(n))
    cell = config.arena_size / per_row
    cells = rng.choice(per_row * per_row, size=n, replace=False)
    sides = rng.uniform(*config.obstacle_side, size=n)
    tall = rng.random(n) < config.tall_fraction
    heights = np.where(
        tall,
        rng.uniform(*config.tall_obstacle_height, size=n),
        rng.uniform(*config.low_obstacle_height, size=n),
    )
    # Jitter keeps the square and a ground robot's passage inside its own grid cell.
    margin = config.ugv.radius + config.collision_distance
    slack = np.maximum(cell - sides - 2 * margin, 0.0)
    jitter = (rng.random((n, 2)) - 0.5) * slack[:, None]
    col, row = cells % per_row, cells // per_row
    centres = -config.arena_size / 2 + (np.stack([col, row], 1) + 0.5) * cell + jitter
    obstacles = np.column_stack([centres, sides, heights])
    return Layout(config.arena_size, obstacles, config.flight_altitude)


def fixed_layout(config: EnvConfig) -> Layout:
    """The layout given in ``config.layout``."""
    assert config.layout is not None
    obstacles = np.array(config.layout, dtype=np.float64).reshape(-1, 4)
    return Layout(config.arena_size, obstacles, config.flight_altitude)


def sample_free_point(
    layout: Layout,
    rng: np.random.Generator,
    clearance: float,
    centre: np.ndarray | None = None,
    distance: tuple[float, float] | None = None,
    tries: int = 2000,
    field: str | None = None,
) -> np.ndarray:
    """A point with at least ``clearance`` to walls and all obstacles.

    With ``centre`` and ``distance``, the point lies in that annulus around ``centre``;
    ``field`` names the config field that set ``distance``, for the error message.
    Raises :class:`InputError` when no point is found (an over-full layout).
    """
    half = layout.half - clearance
    batch = 64
    for _ in range(max(1, tries // batch)):
        if centre is None:
            pts = rng.uniform(-half, half, size=(batch, 2))
        else:
            r = rng.uniform(*distance, size=batch)
            a = rng.uniform(-np.pi, np.pi, size=batch)
            pts = centre + np.stack([r * np.cos(a), r * np.sin(a)], 1)
        ok = layout.clearance(pts) >= clearance
        if ok.any():
            return pts[np.argmax(ok)]
    where = ""
    if centre is not None:
        where = f" {distance[0]:g} to {distance[1]:g} m from {np.round(centre, 2).tolist()}"
    fields = "layout / n_obstacles / obstacle_side" + (f" / {field}" if field else "")
    raise InputError(
        f"{fields}: no point with clearance {clearance:g} m to every wall and obstacle"
        f"{where} found in {tries} tries; allowed: fewer or smaller "
        "obstacles" + (f", or a {field} range with free space in reach" if field else "")
    )
