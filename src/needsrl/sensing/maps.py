"""One-hot semantic maps in each robot's own frame (paper: "Robot observations").

Maps are computed in NumPy from a fine raster of the same layout that built the Bullet
bodies; ``tests/test_sensing.py`` checks them against Bullet's own ``rayTestBatch``.

A map is ``[C, H, W]`` with rows along the robot's forward axis and columns along its left
axis (row index grows forward, column index grows to the left).

* UAV (``top_down``): a square of ``2h + 1`` cells centred on the UAV, world-aligned (the
  quadcopter keeps a fixed yaw, so its frame is the world frame shifted to it). Cells within
  ``obs_range`` are seen from above; corners beyond it are *unknown*.
* UGV and target (``front_view``): ``h`` rows ahead of the robot by ``2h + 1`` columns, in
  the heading frame. A cell is seen when it lies within ``obs_range`` and the field of view,
  and the straight line from the robot to the cell is free of obstacles up to the cell's own
  half-cell (the first obstacle cell on a ray is seen, cells behind it are *unknown*).
"""

from __future__ import annotations

import numpy as np

from needsrl.world.config import RobotConfig
from needsrl.world.geometry import rotation
from needsrl.world.layout import Layout

FREE, LOW_OBSTACLE, TALL_OBSTACLE, TEAM_ROBOT, TARGET_ROBOT, UNKNOWN = range(6)
CHANNELS = ("free", "low_obstacle", "tall_obstacle", "team_robot", "target", "unknown")
N_CHANNELS = len(CHANNELS)
RASTER_RES = 0.05
"""Metres per raster cell; well below every map cell, so lookups are near-exact."""
LOS_STEP = 0.1
"""Spacing in metres of the samples along a line-of-sight ray."""
_EYE = np.eye(N_CHANNELS, dtype=np.uint8)


class Raster:
    """Terrain codes (FREE, LOW_OBSTACLE, TALL_OBSTACLE) of a layout on a fine grid.

    The grid extends ``pad`` metres past the walls, filled with TALL_OBSTACLE (walls are
    taller than any robot), so views that cross a wall need no special case.
    """

    def __init__(self, layout: Layout, pad: float) -> None:
        self.origin = -layout.half - pad
        n = int(np.ceil((layout.arena_size + 2 * pad) / RASTER_RES))
        self.n = n
        grid = np.full((n, n), TALL_OBSTACLE, dtype=np.uint8)  # [ix, iy]
        a, b = self._index(np.array([-layout.half, layout.half]))
        grid[a:b, a:b] = FREE
        lo, hi = layout.lo, layout.hi
        for k in range(len(layout.obstacles)):
            (x0, y0), (x1, y1) = self._index(lo[k]), self._index(hi[k])
            code = TALL_OBSTACLE if layout.tall[k] else LOW_OBSTACLE
            grid[x0:x1, y0:y1] = np.maximum(grid[x0:x1, y0:y1], code)
        self.grid = grid

    def _index(self, xy: np.ndarray) -> np.ndarray:
        return np.rint((xy - self.origin) / RASTER_RES).astype(np.int64)

    def lookup(self, points: np.ndarray) -> np.ndarray:
        """Terrain code at each point ``[..., 2]``."""
        idx = np.floor((points - self.origin) * (1.0 / RASTER_RES)).astype(np.intp)
        np.clip(idx, 0, self.n - 1, out=idx)
        return self.grid[idx[..., 0], idx[..., 1]]


class MapSensor:
    """The semantic camera of one robot; geometry precomputed once per robot config."""

    def __init__(self, robot: RobotConfig, top_down: bool) -> None:
        self.top_down = top_down
        self.cell = robot.map_cell
        h = robot.map_half_cells
        self.half_cells = h
        cols = (np.arange(2 * h + 1) - h) * self.cell
        if top_down:
            rows = (np.arange(2 * h + 1) - h) * self.cell
        else:
            rows = (np.arange(h) + 0.5) * self.cell
        fwd, left = np.meshgrid(rows, cols, indexing="ij")
        self.shape = fwd.shape
        local = np.stack([fwd, left], -1)  # [H, W, 2]
        dist = np.hypot(fwd, left)
        visible = dist <= robot.obs_range + 1e-9
        if not top_down:
            visible &= np.abs(np.arctan2(left, fwd)) <= np.radians(robot.fov_deg) / 2 + 1e-9
        self.cell_index = np.flatnonzero(visible)
        self.cells = local.reshape(-1, 2)[self.cell_index]  # [K, 2] robot frame
        if not top_down:
            # Samples along each ray, stopping half a cell before the cell centre.
            n_samples = max(1, int(np.ceil(robot.obs_range / LOS_STEP)))
            t = (np.arange(n_samples) + 0.5) * LOS_STEP  # distance along the ray
            d = np.hypot(*self.cells.T)[:, None]
            self.ray_mask = t[None, :] < d - self.cell / 2  # [K, S]
            unit = self.cells / np.maximum(d, 1e-9)
            self.samples = unit[:, None, :] * t[None, :, None]  # [K, S, 2]

    def terrain(self, raster: Raster, position: np.ndarray, heading: float) -> np.ndarray:
        """Category codes ``[H, W]`` (FREE/LOW/TALL/UNKNOWN), without robots."""
        rot = rotation(heading)
        world = position + self.cells @ rot.T
        seen = raster.lookup(world)
        if not self.top_down:
            along = raster.lookup(position + self.samples @ rot.T)
            blocked = ((along != FREE) & self.ray_mask).any(1)
            seen = np.where(blocked, UNKNOWN, seen)
        codes = np.full(self.shape[0] * self.shape[1], UNKNOWN, dtype=np.uint8)
        codes[self.cell_index] = seen
        return codes.reshape(self.shape)

    def cell_of(self, position: np.ndarray, heading: float, point: np.ndarray) -> tuple[int, int] | None:
        """``(row, col)`` of the map cell containing ``point``, or None outside the map."""
        fwd, left = rotation(heading).T @ (point - position)
        h = self.half_cells
        col = int(np.floor(left / self.cell + 0.5)) + h
        if self.top_down:
            row = int(np.floor(fwd / self.cell + 0.5)) + h
        else:
            row = int(np.floor(fwd / self.cell))
        if 0 <= row < self.shape[0] and 0 <= col < self.shape[1]:
            return row, col
        return None

    def observe(
        self,
        raster: Raster,
        position: np.ndarray,
        heading: float,
        seen_robots: list[tuple[np.ndarray, int]],
    ) -> np.ndarray:
        """The one-hot map ``uint8 [C, H, W]``.

        ``seen_robots``: ``(position, channel)`` of each robot this one sees (decided by the
        caller from exact geometry); each marks the cell it stands in.
        """
        codes = self.terrain(raster, position, heading)
        for point, channel in seen_robots:
            rc = self.cell_of(position, heading, point)
            if rc is not None:
                codes[rc] = channel
        return one_hot(codes)


def one_hot(codes: np.ndarray) -> np.ndarray:
    """``[H, W]`` category codes -> ``uint8 [C, H, W]`` one-hot map."""
    return np.ascontiguousarray(_EYE[codes].transpose(2, 0, 1))
