"""What keeping sight takes where obstacles block it (issue 9): the scripted
``greedy_pursuit`` team with its UAV stopping at other distances than its d* (2 m), against
``evasive`` on the evaluation episodes, every return still by the paper's rewards (d* in
Eq. 3 unchanged). Usage: ``python scripts/pursuit_stop_distance.py [--scenario occluded]
[--episodes 100] [STOP ...]`` (default stops 2.0 1.5 1.0 0.5 0.0); prints a markdown table."""

from __future__ import annotations

import argparse

from needsrl.experiments.evaluate import EVAL_SEED, evaluate_scripted
from needsrl.policies import GreedyPursuit
from needsrl.world.config import SCENARIOS, UAV, EnvConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stops", nargs="*", type=float, default=[2.0, 1.5, 1.0, 0.5, 0.0])
    parser.add_argument("--scenario", choices=SCENARIOS, default="occluded")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    print(f"`greedy_pursuit` vs `evasive`, {args.scenario}, {args.episodes} evaluation episodes")
    print(f"(seeds from {EVAL_SEED:,}); the UAV stops at STOP m, the UGV at its d*.\n")
    print("| UAV stops at | success | team return | UAV / UGV return | UAV sees the target |")
    print("|---:|---:|---:|---:|---:|")
    for stop in args.stops:
        team = GreedyPursuit(stop={UAV: stop})
        config = EnvConfig.preset(args.scenario)
        s = evaluate_scripted(team, "evasive", args.episodes, config)
        r = s["returns"]
        print(
            f"| {stop:g} m | {s['success_rate']:.2f} | {s['team_return']:.1f} | "
            f"{r['uav_0']:.1f} / {r['ugv_0']:.1f} | {s['in_view_fraction']['uav_0']:.3f} |"
        )


if __name__ == "__main__":
    main()
