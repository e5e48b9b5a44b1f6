"""One-hot semantic maps in each robot's own frame (paper: "Robot observations").

Maps are exact: cells are classified by point-in-box tests and occlusion by segment-box
tests against the obstacles near the robot, computed in NumPy from the layout that built
the Bullet bodies; ``tests/test_sensing.py`` checks them against Bullet's own
``rayTestBatch``.

A map is ``[C, H, W]`` with rows along the robot's forward axis and columns along its left
axis (row index grows forward, column index grows to the left).

* UAV (``top_down``): a square of ``2h + 1`` cells centred on the UAV, world-aligned (the
  quadcopter keeps a fixed yaw, so its frame is the world frame shifted to it). Cells within
  ``obs_range`` are seen from above; corners beyond it are *unknown*. In the ``occluded``
  scenario a cell is also *unknown* when the 3-D segment from the camera (UAV x, y,
  flight altitude) to the cell's sight point passes through an obstacle or wall box: the
  point half a cell short of the cell's centre along the ray, at a robot's centre height
  on free ground (seen when a robot standing there would be) and ``SIGHT_LIFT`` above an
  obstacle's top, capped at the camera height (a tall block's side faces the camera).
* UGV and target (``front_view``): ``h`` rows ahead of the robot by ``2h + 1`` columns, in
  the heading frame. A cell is seen when it lies within ``obs_range`` and the field of view,
  and the straight line from the robot to the cell is free of obstacles up to the cell's own
  half-cell (the first obstacle cell on a ray is seen, cells behind it are *unknown*).
"""

from __future__ import annotations

import math

import numpy as np

from needsrl.world.config import RobotConfig
from needsrl.world.geometry import rotation, segment_hits_box, sight_blocked
from needsrl.world.layout import Layout

FREE, LOW_OBSTACLE, TALL_OBSTACLE, TEAM_ROBOT, TARGET_ROBOT, UNKNOWN = range(6)
CHANNELS = ("free", "low_obstacle", "tall_obstacle", "team_robot", "target", "unknown")
N_CHANNELS = len(CHANNELS)
_CHANNEL_IDS = np.arange(N_CHANNELS, dtype=np.uint8)[:, None, None]
SIGHT_LIFT = 0.02
"""Metres above an obstacle's top of its cells' sight point: the ray never grazes that top."""


def terrain_boxes(layout: Layout, pad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lo [M, 2], hi [M, 2], codes [M])``: the obstacles (LOW/TALL), then 4 wall slabs.

    The wall slabs are TALL and reach ``pad`` metres past the arena, as the Bullet walls do,
    so a view that crosses a wall needs no special case.
    """
    h, e = layout.half, layout.half + pad
    walls_lo = np.array([[-e, -e], [h, -e], [-e, -e], [-e, h]])
    walls_hi = np.array([[-h, e], [e, e], [e, -h], [e, e]])
    lo = np.concatenate([layout.lo, walls_lo])
    hi = np.concatenate([layout.hi, walls_hi])
    codes = np.concatenate(
        [np.where(layout.tall, TALL_OBSTACLE, LOW_OBSTACLE), [TALL_OBSTACLE] * 4]
    )
    return lo, hi, codes.astype(np.uint8)


def terrain_heights(layout: Layout, wall_height: float) -> np.ndarray:
    """``[M]`` heights of the boxes of :func:`terrain_boxes`, in its order (walls last)."""
    return np.append(layout.obstacles[:, 3], [wall_height] * 4)


class MapSensor:
    """The semantic camera of one robot; geometry precomputed once per robot config.

    ``occlusion=(camera_z, ground_z)`` (top-down only) makes obstacles block the view from
    a camera at height ``camera_z``; free cells are sighted at ``ground_z``.
    """

    def __init__(
        self, robot: RobotConfig, top_down: bool, occlusion: tuple[float, float] | None = None
    ) -> None:
        if occlusion is not None and not top_down:
            raise ValueError("occlusion: only a top-down sensor takes it")
        self.top_down = top_down
        self.occlusion = occlusion
        self.obs_range, self.fov_deg = robot.obs_range, robot.fov_deg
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
        dist = np.hypot(self.cells[:, 0], self.cells[:, 1])
        # Rays stop half a cell short of the cell centre: the cell's own box does not hide it.
        keep = np.maximum(dist - self.cell / 2, 0.0) / np.maximum(dist, 1e-9)
        self.ray_ends = self.cells * keep[:, None]  # [K, 2]
        self.reach = float(dist.max()) + self.cell
        template = np.full(fwd.size, UNKNOWN, dtype=np.uint8)
        template[self.cell_index] = FREE
        self.template = template.reshape(self.shape)
        self.outside = self.template == UNKNOWN

    def terrain(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        box_codes: np.ndarray,
        position: np.ndarray,
        heading: float,
        heights: np.ndarray | None = None,
    ) -> np.ndarray:
        """Category codes ``[H, W]`` (FREE/LOW/TALL/UNKNOWN) of one view, without robots.

        ``lo, hi [M, 2]`` and ``box_codes [M]``: the terrain boxes (``terrain_boxes``);
        ``heights [M]`` (``terrain_heights``): needed only with occlusion.
        """
        near = np.ones((1, len(lo)), bool)
        tops = None if heights is None else heights[None]
        return self.terrain_batch(
            lo[None], hi[None], box_codes[None], near, position[None], np.array([heading]), tops
        )[0]

    def terrain_batch(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        box_codes: np.ndarray,
        near: np.ndarray,
        positions: np.ndarray,
        headings: np.ndarray,
        heights: np.ndarray | None = None,
    ) -> np.ndarray:
        """Category codes ``[B, H, W]`` of ``B`` views, without robots.

        ``lo, hi [B, M, 2]``, ``box_codes [B, M]``: each world's terrain boxes; ``near
        [B, M]``: the boxes within ``self.reach`` of each robot (others cannot matter).
        ``positions [B, 2]``, ``headings [B]``; ``heights [B, M]``: the boxes' heights,
        needed only with occlusion.
        """
        b = len(positions)
        codes = np.repeat(self.template[None], b, axis=0)
        counts = near.sum(1)
        worlds = np.flatnonzero(counts)
        if len(worlds) == 0:
            return codes
        # Gather each world's near boxes first, padded to the largest count by repeating
        # that world's first near box (a repeat changes neither a max nor an any).
        m = int(counts.max())
        order = np.argsort(~near[worlds], axis=1, kind="stable")[:, :m]  # near boxes first
        slot_ok = np.arange(m)[None, :] < counts[worlds, None]
        order = np.where(slot_ok, order, order[:, :1])
        rows = worlds[:, None]
        lo, hi, bc = lo[rows, order], hi[rows, order], box_codes[rows, order]  # [W, m, ...]
        pos = positions[worlds]
        if self.top_down:
            tops = None
            if self.occlusion is not None:
                if heights is None:
                    raise ValueError("heights: an occluded sensor needs the boxes' heights")
                tops = heights[rows, order]
            codes[worlds] = self._top_down_codes(lo, hi, bc, pos, tops)
            return codes
        c, s = np.cos(headings[worlds]), np.sin(headings[worlds])
        rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # [W, 2, 2]
        world = pos[:, None, :] + np.einsum("kj,wij->wki", self.cells, rot)  # [W, K, 2]
        w4 = world[:, :, None, :]
        inside = ((w4 >= lo[:, None]) & (w4 <= hi[:, None])).all(-1)  # [W, K, m]
        seen = np.where(inside, bc[:, None, :], FREE).max(-1).astype(np.uint8)
        ends = pos[:, None, :] + np.einsum("kj,wij->wki", self.ray_ends, rot)
        starts = np.broadcast_to(pos[:, None, :], ends.shape)
        blocked = segment_hits_box(starts, ends, lo[:, None], hi[:, None]).any(-1)  # [W, K]
        seen[blocked] = UNKNOWN
        flat = codes[worlds].reshape(len(worlds), -1)
        flat[:, self.cell_index] = seen
        codes[worlds] = flat.reshape(len(worlds), *self.shape)
        return codes

    def _top_down_codes(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        box_codes: np.ndarray,
        pos: np.ndarray,
        tops: np.ndarray | None,
    ) -> np.ndarray:
        # The top-down grid is world-aligned, so the cells whose centres a box covers form an
        # index rectangle [r0, r1] x [c0, c1] (exact, no sampling).
        h, cell, n = self.half_cells, self.cell, self.shape[0]
        rel_lo = (lo - pos[:, None, :]) / cell + h  # [W, m, 2]
        rel_hi = (hi - pos[:, None, :]) / cell + h
        first, last = np.ceil(rel_lo), np.floor(rel_hi)
        idx = np.arange(n)
        in_r = (idx >= first[..., 0, None]) & (idx <= last[..., 0, None])  # [W, m, n]
        in_c = (idx >= first[..., 1, None]) & (idx <= last[..., 1, None])
        cover = in_r[..., :, None] & in_c[..., None, :]  # [W, m, n, n]
        codes = (cover * box_codes[..., None, None]).max(1).astype(np.uint8)
        if tops is not None:
            self._hide_occluded(codes, cover, lo, hi, tops, pos)
        codes[:, self.outside] = UNKNOWN
        return codes

    def _hide_occluded(
        self,
        codes: np.ndarray,
        cover: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        tops: np.ndarray,
        pos: np.ndarray,
    ) -> None:
        """Mark in ``codes [W, n, n]`` the in-range cells the camera's line of sight misses."""
        camera_z, ground_z = self.occlusion
        w = len(pos)
        # The highest box top over each cell's centre (0: free), for the in-range cells.
        top = (cover * tops[..., None, None]).max(1).reshape(w, -1)[:, self.cell_index]
        z = np.where(top > 0, np.minimum(top + SIGHT_LIFT, camera_z), ground_z)  # [W, K]
        ends = np.concatenate([pos[:, None, :] + self.ray_ends, z[..., None]], -1)
        eyes = np.broadcast_to(np.append(pos, np.full((w, 1), camera_z), 1)[:, None], ends.shape)
        hidden = sight_blocked(eyes, ends, lo[:, None], hi[:, None], tops[:, None])  # [W, K]
        flat = codes.reshape(w, -1)
        flat[:, self.cell_index] = np.where(hidden, UNKNOWN, flat[:, self.cell_index])

    def cell_centres(self, position: np.ndarray, heading: float) -> np.ndarray:
        """World coordinates ``[H, W, 2]`` of every map cell's centre."""
        h, n_rows = self.half_cells, self.shape[0]
        rows = (np.arange(n_rows) - h) if self.top_down else (np.arange(n_rows) + 0.5)
        cols = np.arange(self.shape[1]) - h
        fwd, left = np.meshgrid(rows * self.cell, cols * self.cell, indexing="ij")
        return position + np.stack([fwd, left], -1) @ rotation(heading).T

    def cell_of(
        self, position: np.ndarray, heading: float, point: np.ndarray
    ) -> tuple[int, int] | None:
        """``(row, col)`` of the map cell containing ``point``, or None outside the map."""
        dx, dy = float(point[0] - position[0]), float(point[1] - position[1])
        c, s = math.cos(heading), math.sin(heading)
        fwd, left = c * dx + s * dy, -s * dx + c * dy
        h = self.half_cells
        col = math.floor(left / self.cell + 0.5) + h
        if self.top_down:
            row = math.floor(fwd / self.cell + 0.5) + h
        else:
            row = math.floor(fwd / self.cell)
        if 0 <= row < self.shape[0] and 0 <= col < self.shape[1]:
            return row, col
        return None


def one_hot(codes: np.ndarray) -> np.ndarray:
    """``[..., H, W]`` category codes -> ``uint8 [..., C, H, W]`` one-hot maps."""
    # A comparison against each channel index makes the planes directly in [C, H, W] order.
    return (codes[..., None, :, :] == _CHANNEL_IDS).view(np.uint8)
