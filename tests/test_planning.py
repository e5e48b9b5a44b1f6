"""The planners the scripted policies steer by: ``CostField``'s path costs against a
reference Dijkstra, around a winding maze, and the layout's clearance grid."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl import EnvConfig


def _dijkstra(cost: np.ndarray, goal: tuple[int, int], h: float) -> np.ndarray:
    """Reference shortest paths on the 8-neighbour grid (the CostField's graph), by heap."""
    import heapq

    n = len(cost)
    d = np.full((n, n), np.inf)
    d[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        dist, (i, j) = heapq.heappop(heap)
        if dist > d[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < n and 0 <= b < n:
                    nd = dist + h * np.hypot(di, dj) * 0.5 * (cost[i, j] + cost[a, b])
                    if nd < d[a, b]:
                        d[a, b] = nd
                        heapq.heappush(heap, (nd, (a, b)))
    return d


@pytest.mark.parametrize("seed", range(4))
def test_cost_field_is_the_shortest_path_of_its_grid(seed):
    from needsrl.policies.planning import CostField
    from needsrl.world.layout import random_layout

    config = EnvConfig(arena_size=12.0, n_obstacles=4, destination_min_distance=5.0)
    rng = np.random.default_rng(seed)
    layout = random_layout(config, rng)
    goal = rng.uniform(-5, 5, 2)
    field = CostField(layout, goal, inflate=0.4, aerial=False)
    n, h = field.n, field.h
    centres = -layout.half + (np.arange(n) + 0.5) * h
    clear = layout.grid_clearance(centres)
    slack = np.clip(1.0 - (clear - 0.4), 0.0, 1.0)
    cost = np.where(clear >= 0.4, 1.0 + 2.0 * slack, np.where(clear > 0, 10.0, np.inf))
    gi, gj = field._cell(goal)
    expected = _dijkstra(cost, (int(gi), int(gj)), h)
    reachable = np.isfinite(expected)
    np.testing.assert_allclose(field.costs[reachable], expected[reachable], rtol=1e-12)
    assert (field.costs[~reachable] > expected[reachable].max()).all()


def _maze(side: float):
    """40 m arena, 8 walls of 18 squares (centres 2 m apart) open at alternate ends: solid
    for ``side=2`` (paths wind through 9 corridors), 1 m gaps for ``side=1`` (run straight)."""
    from needsrl.world.layout import Layout

    rows = []
    for k, y in enumerate(np.arange(-14.0, 15.0, 4.0)):
        xs = np.arange(-19.0, 16.0, 2.0) if k % 2 == 0 else np.arange(-15.0, 20.0, 2.0)
        rows += [(x, y, side, 5.0) for x in xs]
    return Layout(40.0, np.array(rows), 3.0)


def test_cost_field_follows_a_winding_maze():
    """The long path through every corridor (its build time, which a wavefront made grow
    with that length, is measured by ``needsrl bench env``, not asserted here)."""
    from needsrl.policies.planning import CostField

    goal = np.array([-19.0, -19.0])
    winding = CostField(_maze(2.0), goal, 0.4, aerial=False)(np.array([19.0, 19.0]))
    straight = CostField(_maze(1.0), goal, 0.4, aerial=False)(np.array([19.0, 19.0]))
    assert winding > 600.0 and straight < 200.0, (winding, straight)


@pytest.mark.parametrize("aerial", [False, True])
def test_grid_clearance_equals_pointwise_clearance(aerial):
    from needsrl.world.layout import random_layout

    rng = np.random.default_rng(7)
    for _ in range(5):
        layout = random_layout(EnvConfig(), rng)
        centres = np.linspace(-layout.half, layout.half, 37)
        grid = np.stack(np.meshgrid(centres, centres, indexing="ij"), -1)
        np.testing.assert_array_equal(
            layout.grid_clearance(centres, aerial=aerial), layout.clearance(grid, aerial=aerial)
        )
