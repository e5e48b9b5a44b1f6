"""A target that hides from the UAV's camera: a held-out opponent for scoring teams.

Added on 2026-12-21, after every run reported in BENCHMARKS.md and docs/REPRODUCTION.md
up to that day, so no config or hyperparameter of those runs was chosen with it in view.
No default config trains against it (the team's sparring target is ``evasive``, its
checkpoint selection ``to_destination``): it is one of the "strategies that are not in the
project" a learned team should also be judged against.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_erosion

from needsrl.configs import InputError
from needsrl.policies.planning import CostField, Lookahead, full_speed
from needsrl.world.config import TARGET, UAV, UGV
from needsrl.world.geometry import sight_blocked
from needsrl.world.state import WorldState


def unseen_cells(state: WorldState, centres: np.ndarray, buffer: float) -> np.ndarray:
    """``[n, n]`` bool: the cells ``(centres[i], centres[j])`` where the UAV's camera would
    not see the target, with ``buffer`` m of margin on its view range.

    A cell is unseen beyond the UAV's ``obs_range + buffer``, and, in a scenario with
    occluded sight (``config.occluded``), behind an obstacle that the line from the camera
    (the UAV's x, y at ``flight_altitude``) to the target's centre there passes through
    (:func:`~needsrl.world.geometry.sight_blocked`, the env's own test). In ``paper`` the
    UAV sees through obstacles, and only the range hides. The env also tests the four wall
    slabs; they cannot block a line between two points inside the arena, so the blocks
    alone give the same answer.
    """
    cfg, layout = state.config, state.layout
    uav = state.positions[UAV]
    gx, gy = np.meshgrid(centres, centres, indexing="ij")
    far = np.hypot(gx - uav[0], gy - uav[1]) > cfg.uav.obs_range + buffer
    if not cfg.occluded or not len(layout.obstacles):
        return far
    near = ~far
    points = np.stack([gx[near], gy[near], np.full(int(near.sum()), cfg.target.radius)], -1)
    eye = np.broadcast_to([uav[0], uav[1], cfg.flight_altitude], points.shape)
    hidden = far.copy()
    lo, hi = layout.lo[None], layout.hi[None]
    hidden[near] = sight_blocked(eye, points, lo, hi, layout.obstacles[None, :, 3])
    return hidden


class Hide:
    """Go to the nearest place the UAV's camera cannot see, and stay there (target only).

    Each step the cover is the free cells of a 0.5 m grid that the UAV cannot see
    (:func:`unseen_cells`: beyond its view range plus ``buffer`` m, or, where obstacles
    block sight, in the shadow of one), shrunk by one cell so that the target stands inside
    a shadow rather than on its edge. The target takes the look-ahead heading with the
    lowest path cost to the nearest cover (a :class:`CostField` with every cover cell as a
    goal) plus ``flee_weight`` times how far the point lies inside the UGV's view range
    plus ``buffer``, for points inside the UGV's field of view widened by ``cone_margin``
    radians (outside it the UGV's camera does not see, and a disc around the UGV would
    outweigh the way to cover); in cover and out of the UGV's view it stands still. The
    cover is found
    again once the UAV has moved ``replan`` m. It ignores its destination: all it wants is
    not to be seen. Privileged like every script: it knows where the UAV is.
    """

    def __init__(
        self,
        flee_weight: float = 4.0,
        buffer: float = 1.0,
        replan: float = 0.5,
        cone_margin: float = np.pi / 6,
    ) -> None:
        self.flee_weight = flee_weight
        self.buffer = buffer
        self.replan = replan
        self.cone_margin = cone_margin
        self.field: CostField | None = None
        self.seen_from: np.ndarray | None = None
        """Where the UAV was when the cover was last found (None: not yet this episode)."""
        self.found_in: object = None
        """The layout that cover was found in."""
        self.free: tuple[object, np.ndarray, np.ndarray] | None = None
        """(layout, grid centres, free cells): the layout's part of the cover, kept while
        the layout is the same (the cover is found again every few steps)."""

    def reset(self, rng: np.random.Generator) -> None:
        self.field = None
        self.seen_from = None
        self.found_in = None

    def _cover_field(self, state: WorldState) -> CostField | None:
        """Path costs to the nearest cover, or None when there is no cover at all."""
        uav = state.positions[UAV]
        # Judged by where the cover was found from, not by the field: "no cover" holds
        # until the UAV moves too, rather than being searched for again every step.
        stale = (
            self.seen_from is None
            or self.found_in is not state.layout
            or float(np.hypot(*(uav - self.seen_from))) >= self.replan
        )
        if not stale:
            return self.field
        layout = state.layout
        inflate = state.config.target.radius + 0.1
        if self.free is None or self.free[0] is not layout:
            _, _, centres = CostField.grid(layout)
            self.free = (layout, centres, layout.grid_clearance(centres) >= inflate)
        _, centres, free = self.free
        unseen = unseen_cells(state, centres, self.buffer)
        # Inside a shadow, not on its edge; blocks and walls are no edge (nothing is seen
        # there), so the cells right behind a block, the deepest shadow, stay cover. A
        # layout where only edges are unseen keeps those.
        cover = binary_erosion(unseen | ~free, border_value=1) & free
        if not cover.any():
            cover = unseen & free
        i, j = np.nonzero(cover)
        self.seen_from, self.found_in = uav.copy(), layout
        self.field = None
        if len(i):
            goals = np.stack([centres[i], centres[j]], 1)
            self.field = CostField(layout, goals, inflate, aerial=False)
        return self.field

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise InputError(f"hide drives {TARGET!r} only, not {agent!r}")
        look = Lookahead(state, agent)
        q = look.points
        robot = state.config.ugv
        d = q - state.positions[UGV]
        bearing = np.arctan2(d[:, 1], d[:, 0]) - state.headings[UGV]
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        in_view = np.abs(bearing) <= np.radians(robot.fov_deg) / 2 + self.cone_margin
        inside = np.maximum(robot.obs_range + self.buffer - np.hypot(d[:, 0], d[:, 1]), 0.0)
        score = self.flee_weight * inside * in_view
        field = self._cover_field(state)
        if field is not None:
            score = score + field(q)
        else:  # nowhere unseen: away from the UAV
            score = score - np.hypot(*(q - state.positions[UAV]).T)
        return np.clip(full_speed(look.best(score)), -1.0, 1.0).astype(np.float32)
