"""Path planning and steering for the scripted policies: grid path costs, look-ahead
headings, wall and obstacle repulsion, and the straight-line test."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from needsrl.world.config import UAV
from needsrl.world.geometry import segment_hits_box
from needsrl.world.layout import Layout
from needsrl.world.state import WorldState

# Each undirected 8-neighbour edge once: right, up, and the two diagonals.
_MOVES = ((1, 0), (0, 1), (1, 1), (1, -1))


def _shortest_paths(cost: np.ndarray, sources: np.ndarray, h: float) -> np.ndarray:
    """Path lengths ``[n * n]`` from the nearest of the flat cells ``sources`` over the
    8-neighbour grid of ``cost [n, n]`` (``inf``: blocked) with cells ``h`` m apart; ``inf``
    where unreachable."""
    n = len(cost)
    index = np.arange(n * n).reshape(n, n)
    rows, cols, weights = [], [], []
    for dx, dy in _MOVES:
        a = slice(0, n - dx), slice(max(0, -dy), n - max(0, dy))
        b = slice(dx, n), slice(max(0, dy), n - max(0, -dy))
        w = (h * float(np.hypot(dx, dy)) * 0.5) * (cost[a] + cost[b])
        keep = np.isfinite(w)  # no edge into or out of a blocked cell
        rows.append(index[a][keep])
        cols.append(index[b][keep])
        weights.append(w[keep])
    graph = csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n * n,) * 2
    )
    if len(sources) == 1:  # one goal: the single-source search (the scripts' usual case)
        return dijkstra(graph, directed=False, indices=int(sources[0]))
    return dijkstra(graph, directed=False, indices=sources, min_only=True)


class CostField:
    """Path costs to a goal over a grid of the free space of one robot's layer.

    A metre costs 1 in the open, up to 3 within ``influence`` of the ``inflate`` margin
    around hazards and 10 inside that margin (so a robot there still finds its way out and
    tight passages stay usable); cells inside obstacles are blocked. A move between
    8-neighbour cells costs its length times the mean cost of its two cells; the field is
    the shortest path of that graph to the goal's cell (Dijkstra, so the work grows with
    the number of cells rather than with cells times path length). ``goal`` is one point
    ``(2,)`` or several ``[K, 2]``; with several, the cost is to the nearest of them.
    """

    def __init__(
        self,
        layout: Layout,
        goal: np.ndarray,
        inflate: float,
        aerial: bool,
        cell: float = 0.5,
        influence: float = 1.0,
    ) -> None:
        self.layout, self.goal = layout, np.array(goal, dtype=np.float64)
        n, h, centres = self.grid(layout, cell)
        self.n, self.h = n, h
        clear = layout.grid_clearance(centres, aerial=aerial)
        slack = np.clip(1.0 - (clear - inflate) / influence, 0.0, 1.0)
        cost = np.where(clear >= inflate, 1.0 + 2.0 * slack, np.where(clear > 0, 10.0, np.inf))
        gi, gj = self._cell(self.goal.reshape(-1, 2))
        d = _shortest_paths(cost, np.unique(gi * n + gj), h).reshape(n, n)
        finite = np.isfinite(d)
        # Blocked or unreachable cells: worse than any reachable one, so paths avoid them.
        self.costs = np.where(finite, d, (d[finite].max() if finite.any() else 0.0) + 100.0)

    @staticmethod
    def grid(layout: Layout, cell: float = 0.5) -> tuple[int, float, np.ndarray]:
        """The field's grid over ``layout``: ``(n, h, centres)``, ``n x n`` cells ``h`` m
        wide (about ``cell``), cell ``(i, j)`` centred at ``(centres[i], centres[j])``."""
        half = layout.half
        n = max(2, int(np.ceil(2 * half / cell)))
        h = 2 * half / n
        return n, h, -half + (np.arange(n) + 0.5) * h

    def _cell(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ij = np.floor((np.asarray(points) + self.layout.half) / self.h).astype(int)
        ij = np.clip(ij, 0, self.n - 1)
        return ij[..., 0], ij[..., 1]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated path cost at ``points [..., 2]``."""
        u = (np.asarray(points) + self.layout.half) / self.h - 0.5
        u = np.clip(u, 0.0, self.n - 1.0)
        i0 = np.minimum(np.floor(u).astype(int), self.n - 2)
        f = u - i0
        c = self.costs
        a, b = i0[..., 0], i0[..., 1]
        fx, fy = f[..., 0], f[..., 1]
        return (
            c[a, b] * (1 - fx) * (1 - fy)
            + c[a + 1, b] * fx * (1 - fy)
            + c[a, b + 1] * (1 - fx) * fy
            + c[a + 1, b + 1] * fx * fy
        )


_ANGLES = np.linspace(-np.pi, np.pi, 24, endpoint=False)
_DIRECTIONS = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], 1)


class Lookahead:
    """The candidate moves of one robot at one step: 24 headings, ``lookahead`` m ahead.

    ``points`` are the 24 look-ahead points and, last, the robot's own position; several
    scores over the same points (as :class:`~needsrl.policies.scripted.Evasive` weighs)
    share one clearance test and one evaluation of each score term.
    """

    def __init__(self, state: WorldState, agent: str, lookahead: float = 0.5) -> None:
        p = state.positions[agent]
        radius = state.config.robot(agent).radius
        ahead = p + lookahead * _DIRECTIONS
        self.points = np.concatenate([ahead, p[None]])
        self.clear = state.layout.clearance(ahead, aerial=agent == UAV) >= radius + 0.05
        """``[24]`` bool: directions whose look-ahead point is clear of the robot's layer."""

    def best(self, scores: np.ndarray) -> np.ndarray:
        """The unit heading with the lowest of ``scores`` (over :attr:`points`) among clear
        directions; zero when none is clear or when standing still scores best."""
        if not self.clear.any():
            return np.zeros(2)
        values = np.where(self.clear, scores[:-1], np.inf)
        k = int(np.argmin(values))
        return _DIRECTIONS[k] if values[k] < scores[-1] - 1e-9 else np.zeros(2)


def best_heading(
    state: WorldState,
    agent: str,
    score: Callable[[np.ndarray], np.ndarray],
    lookahead: float = 0.5,
) -> np.ndarray:
    """The unit direction whose point ``lookahead`` m ahead has the lowest ``score``.

    Directions whose look-ahead point is not clear of the robot's layer are skipped; zero
    when none is clear or when standing still scores best.
    """
    look = Lookahead(state, agent, lookahead)
    return look.best(score(look.points)) if look.clear.any() else np.zeros(2)


def full_speed(direction: np.ndarray) -> np.ndarray:
    """The action of full speed along ``direction``: scaled so its larger component is 1.

    The per-axis limits make the action box a square, so only this reaches its edge in
    every direction (a unit heading times ``max_speed`` stops short off the axes).
    """
    d = np.asarray(direction, dtype=np.float64)
    m = float(np.abs(d).max())
    return d / m if m > 1e-9 else np.zeros(2)


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` scaled to length 1 (zeros for a zero vector)."""
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else np.zeros(2)


def avoidance(state: WorldState, agent: str, influence: float = 1.5) -> np.ndarray:
    """Repulsion from walls and the obstacles of the robot's layer within ``influence`` m.

    Each hazard pushes along its outward normal with strength ``1 - clearance / influence``.
    """
    p = state.positions[agent]
    layout = state.layout
    radius = state.config.robot(agent).radius
    push = np.zeros(2)
    half = layout.half
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            gap = half - sign * p[axis] - radius
            if gap < influence:
                push[axis] -= sign * (1.0 - max(gap, 0.0) / influence)
    lo, hi = layout.boxes(aerial=agent == UAV)
    if len(lo):
        nearest = np.clip(p, lo, hi)  # [N, 2]
        away = p - nearest
        gap = np.hypot(away[:, 0], away[:, 1]) - radius
        near = gap < influence
        for a, g in zip(away[near], gap[near], strict=True):
            push += unit(a) * (1.0 - max(g, 0.0) / influence)
    return push


def blocked(state: WorldState, agent: str, goal: np.ndarray) -> bool:
    """Whether the straight line to ``goal`` crosses an obstacle of the robot's layer."""
    lo, hi = state.layout.boxes(aerial=agent == UAV)
    if not len(lo):
        return False
    margin = state.config.robot(agent).radius
    hits = segment_hits_box(state.positions[agent], np.asarray(goal), lo - margin, hi + margin)
    return bool(hits.any())


class FieldCache:
    """Per-robot cache of :class:`CostField` s, rebuilt when layout or goal change."""

    def __init__(self) -> None:
        self.cache: dict[str, CostField] = {}

    def clear(self) -> None:
        self.cache = {}

    def get(
        self, state: WorldState, agent: str, goal: np.ndarray, tolerance: float = 0.0
    ) -> CostField:
        field = self.cache.get(agent)
        if (
            field is None
            or field.layout is not state.layout
            or float(np.hypot(*(field.goal - goal))) > tolerance
        ):
            radius = state.config.robot(agent).radius
            field = CostField(state.layout, goal, radius + 0.1, aerial=agent == UAV)
            self.cache[agent] = field
        return field
