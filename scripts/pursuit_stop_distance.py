"""What keeping sight takes where obstacles block it (issue 9): the scripted
``greedy_pursuit`` team with its UAV stopping at other distances than its d* (2 m), against
``evasive`` on the evaluation episodes, every return still by the paper's rewards (d* in
Eq. 3 unchanged). ``--uav-cell C ...`` also rounds where the UAV heads to the grid of a
top-down map of C-metre cells centred on it (0: exact), as the target's cell in its
semantic map is all a learned UAV sees of where the target is (``UAV`` map_cell: 1 m;
out of sight the script still reads it, as ``greedy_pursuit`` does). Usage: ``python
scripts/pursuit_stop_distance.py [STOP ...] [--uav-cell C ...] [--scenario occluded]
[--episodes 100]`` (default stops 2.0 1.5 1.0 0.5 0.0, cell 0); prints a markdown table."""

from __future__ import annotations

import argparse

import numpy as np

from needsrl.experiments.evaluate import EVAL_SEED, evaluate_scripted
from needsrl.policies import GreedyPursuit
from needsrl.world.config import SCENARIOS, TARGET, UAV, EnvConfig
from needsrl.world.state import WorldState


class GridGreedyPursuit(GreedyPursuit):
    """``greedy_pursuit`` whose UAV knows the target's offset only to its map's grid: the
    centre of the ``cell``-metre cell, in the UAV-centred world-aligned map, that holds the
    target (``MapSensor.cell_of`` rounds the same way)."""

    def __init__(self, cell: float, stop: dict[str, float]) -> None:
        super().__init__(stop=stop)
        self.cell = cell

    def goal(self, state: WorldState, agent: str) -> np.ndarray:
        q = state.positions[TARGET]
        if agent != UAV or self.cell == 0:
            return q
        p = state.positions[agent]
        return p + np.floor((q - p) / self.cell + 0.5) * self.cell


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stops", nargs="*", type=float, default=[2.0, 1.5, 1.0, 0.5, 0.0])
    parser.add_argument("--scenario", choices=SCENARIOS, default="occluded")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--uav-cell", nargs="+", type=float, default=[0.0], metavar="C")
    args = parser.parse_args()
    if any(c < 0 for c in args.uav_cell):
        parser.error(f"--uav-cell: got {args.uav_cell}; allowed: metres >= 0 (0: exact)")
    print(f"`greedy_pursuit` vs `evasive`, {args.scenario}, {args.episodes} evaluation episodes")
    print(f"(seeds from {EVAL_SEED:,}); the UAV stops at STOP m, the UGV at its d*; the UAV")
    print("heads for the target's cell in a map of C-metre cells (0: its exact position).\n")
    print("| C | UAV stops at | success | team return | UAV / UGV return | UAV sees the target |")
    print("|---:|---:|---:|---:|---:|---:|")
    config = EnvConfig.preset(args.scenario)
    for cell in args.uav_cell:
        for stop in args.stops:
            team = GridGreedyPursuit(cell, stop={UAV: stop})
            s = evaluate_scripted(team, "evasive", args.episodes, config)
            r = s["returns"]
            print(
                f"| {cell:g} m | {stop:g} m | {s['success_rate']:.2f} | {s['team_return']:.1f} | "
                f"{r['uav_0']:.1f} / {r['ugv_0']:.1f} | {s['in_view_fraction']['uav_0']:.3f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
