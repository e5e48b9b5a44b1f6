"""The ``needsrl`` command line: ``render`` episodes and ``bench`` the world."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from needsrl.configs import apply_overrides, load_yaml, parse_cli_overrides
from needsrl.world.config import EnvConfig


def _env_config(args: argparse.Namespace) -> EnvConfig:
    config = load_yaml(EnvConfig, args.config) if args.config else EnvConfig()
    return apply_overrides(config, parse_cli_overrides(args.overrides))


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="EnvConfig as YAML (fields of EnvConfig)")
    p.add_argument(
        "overrides", nargs="*", metavar="key=value", help="config overrides, e.g. uav.max_speed=3"
    )


def cmd_render(args: argparse.Namespace) -> int:
    from needsrl.render.episode import render_episodes

    summaries = render_episodes(
        args.out,
        episodes=args.episodes,
        seed=args.seed,
        config=_env_config(args),
        team_policy=args.team,
        target_policy=args.target,
        fmt=args.format,
    )
    for s in summaries:
        print(json.dumps(s, default=str))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "env":
        from needsrl.bench.env_bench import run

        print(run(seconds=args.seconds, num_envs=args.num_envs, seed=args.seed))
    else:
        from needsrl.bench.env_bench import machine
        from needsrl.sensing.check import map_agreement

        result = map_agreement(EnvConfig(), layouts=args.layouts, poses=args.poses, seed=args.seed)
        print(f"Machine: {machine()}")
        print(f"Map cells compared with Bullet rayTestBatch: {result.pop('cells')}")
        for robot, share in result.items():
            print(f"- {robot}: {share:.4%} of cells agree")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="needsrl",
        description="Needs-guided multi-robot tracking (ERG needs + independent PPO).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="run scripted episodes; write a GIF and a needs plot each")
    r.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    r.add_argument("--out", type=Path, default=Path("runs/render"), help="output folder")
    r.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    r.add_argument("--team", default="greedy_pursuit", help="scripted policy of UAV and UGV")
    r.add_argument("--target", default="evasive", help="scripted policy of the target")
    r.add_argument("--format", choices=["gif", "mp4"], default="gif", help="video format")
    _add_config_args(r)
    r.set_defaults(func=cmd_render)

    b = sub.add_parser("bench", help="measure speed (env) or map/Bullet agreement (maps)")
    b.add_argument("what", choices=["env", "maps"])
    b.add_argument("--seconds", type=float, default=8.0, help="seconds per measurement")
    b.add_argument("--num-envs", type=int, default=16, help="worlds in the vector env")
    b.add_argument("--layouts", type=int, default=20, help="random layouts (maps)")
    b.add_argument("--poses", type=int, default=25, help="poses per robot and layout (maps)")
    b.add_argument("--seed", type=int, default=0)
    b.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:  # configuration and input errors: one clear line, no traceback
        print(f"needsrl {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
