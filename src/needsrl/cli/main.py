"""The ``needsrl`` command line: train, evaluate, render and bench (the sweep and paper
experiments are in ``cli/experiments.py``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from needsrl.cli.common import positive as _positive
from needsrl.cli.evaluate import add_evaluate_command
from needsrl.cli.experiments import add_experiment_commands
from needsrl.configs import InputError, apply_overrides, load_yaml, parse_cli_overrides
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
    if args.run is not None:  # a trained team
        from needsrl.experiments.render_run import render_run

        target = args.target or "self"
        result = render_run(
            args.run, args.out, target=target, checkpoint=args.checkpoint, episode=args.episode
        )
        print(json.dumps(result, default=str))
        return 0
    if args.checkpoint != "last" or args.episode != 0:
        raise InputError("--checkpoint and --episode: allowed only with --run (a trained team)")
    from needsrl.render.episode import render_episodes

    summaries = render_episodes(
        args.out,
        episodes=args.episodes,
        seed=args.seed,
        config=_env_config(args),
        team_policy=args.team,
        target_policy=args.target or "evasive",
        fmt=args.format,
    )
    for s in summaries:
        print(json.dumps(s, default=str))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "env":
        from needsrl.bench.env_bench import run

        print(run(seconds=args.seconds, num_envs=args.num_envs, seed=args.seed))
    elif args.what == "train":
        from needsrl.bench.train_bench import run_train_bench

        print(run_train_bench(updates=args.updates or 8, scenario=args.scenario))
    elif args.what == "contest":
        from needsrl.bench.contest_bench import run_contest_bench

        if not args.runs:
            raise InputError("--runs: required for bench contest (one or more run folders)")
        print(run_contest_bench(args.runs, episodes=args.episodes or 100))
    elif args.what == "sweep":
        from needsrl.bench.sweep_bench import run_sweep_bench

        print(run_sweep_bench(updates=args.updates or 20))
    elif args.what == "evasion-bound":
        from needsrl.bench.evasion_bound import run_evasion_bound

        print(
            run_evasion_bound(
                episodes=args.episodes or 20,
                scenario=args.scenario,
                team=args.team,
                iterations=args.iterations,
                contact_free=args.contact_free,
            )
        )
    elif args.what == "target-terms":
        from needsrl.bench.target_terms import run_target_terms

        print(
            run_target_terms(
                args.runs or [], episodes=args.episodes or 25, team=args.team, reward=args.reward
            )
        )
    elif args.what == "libraries":
        from needsrl.bench.libraries_bench import run_libraries_bench

        print(run_libraries_bench(env_steps=args.env_steps or 12_800))
    elif args.what == "learn":
        from needsrl.bench.train_bench import run_learn_bench

        print(
            run_learn_bench(
                minutes=args.minutes, out=args.out, env_steps=args.env_steps, scenario=args.scenario
            )
        )
    else:
        from needsrl.bench.env_bench import machine
        from needsrl.sensing.check import hidden_share, map_agreement
        from needsrl.world.config import SCENARIOS

        print(f"Machine: {machine()}")
        for scenario in SCENARIOS:  # each with its preset (EnvConfig.preset)
            config = EnvConfig.preset(scenario)
            sample = {"layouts": args.layouts, "poses": args.poses, "seed": args.seed}
            result = map_agreement(config, **sample)
            hidden = hidden_share(config, **sample)
            print(f"Scenario {scenario}:")
            print(f"Map cells compared with Bullet rayTestBatch: {result.pop('cells')}")
            for robot, share in result.items():
                print(f"- {robot}: {share:.4%} of cells agree")
            print(
                f"- UAV view hidden: {hidden['cells']:.2%} of in-range cells, "
                f"{hidden['free']:.2%} of in-range free cells"
            )
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from needsrl.training.config import TrainConfig
    from needsrl.training.trainer import Trainer

    if args.resume is not None:
        out = args.resume
        cfg = load_yaml(TrainConfig, out / "config.yaml")
        if args.config is not None:
            cfg = load_yaml(TrainConfig, args.config)
    else:
        if args.out is None:
            raise InputError("--out: required for a new run (or --resume RUN_DIR)")
        out = args.out
        if out.exists() and not out.is_dir():
            raise InputError(f"--out: {out} is a file; allowed: a run folder (created if missing)")
        if (out / "checkpoint.pt").exists():
            raise InputError(
                f"--out: {out} already holds a run; use --resume {out} or a new folder"
            )
        cfg = load_yaml(TrainConfig, args.config) if args.config else TrainConfig()
    cfg = apply_overrides(cfg, parse_cli_overrides(args.overrides))
    with Trainer(cfg, out, resume=args.resume is not None) as trainer:
        history = trainer.run(progress=not args.quiet)
    last = history[-1] if history else {}
    print(
        f"run {out}: {trainer.update} updates, {trainer.env_steps} env-steps, "
        f"last success rate {last.get('charts/success_rate', float('nan')):.2f}"
    )
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from needsrl.deploy.export import export_run

    manifest = export_run(args.run, args.out, checkpoint=args.checkpoint)
    for a, spec in manifest["agents"].items():
        print(f"{a}: {args.out / spec['encode']}, {args.out / spec['decide']}")
    print(
        f"{args.out / 'manifest.json'} (run {args.run}, {args.checkpoint}: update {manifest['update']})"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="needsrl",
        description="Needs-guided multi-robot tracking (ERG needs + independent PPO).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="run scripted episodes; write a GIF and a needs plot each")
    r.add_argument(
        "--episodes", type=_positive, default=1, help="number of scripted episodes (default 1)"
    )
    r.add_argument("--out", type=Path, default=Path("runs/render"), help="output folder")
    r.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    r.add_argument("--team", default="greedy_pursuit", help="scripted policy of UAV and UGV")
    r.add_argument(
        "--target",
        default=None,
        help="the target: a scripted policy (default evasive), or self with --run",
    )
    r.add_argument(
        "--run", type=Path, help="render this trained run's team instead of scripted robots"
    )
    r.add_argument("--format", choices=["gif", "mp4"], default="gif", help="video format")
    r.add_argument("--checkpoint", choices=["last", "best"], default="last", help="with --run")
    r.add_argument(
        "--episode",
        type=int,
        default=0,
        help="with --run: which evaluation episode to render (0: needsrl evaluate's first)",
    )
    _add_config_args(r)
    r.set_defaults(func=cmd_render)

    t = sub.add_parser("train", help="train every robot with its own PPO")
    t.add_argument("--out", type=Path, help="run folder (new run)")
    t.add_argument("--resume", type=Path, help="continue the run in this folder")
    t.add_argument("--config", type=Path, help="TrainConfig as YAML")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument(
        "overrides",
        nargs="*",
        metavar="key=value",
        help="e.g. agent.needs_mode=own env.max_steps=100",
    )
    t.set_defaults(func=cmd_train)

    add_experiment_commands(sub)

    x = sub.add_parser("export", help="each trained robot's network as ONNX (encode, decide)")
    x.add_argument("run", type=Path, help="a run folder")
    x.add_argument("--out", type=Path, required=True, help="folder of the ONNX files")
    x.add_argument("--checkpoint", choices=["last", "best"], default="last")
    x.set_defaults(func=cmd_export)

    add_evaluate_command(sub)

    b = sub.add_parser(
        "bench", help="env speed, map/Bullet agreement, training speed, learning (BENCHMARKS.md)"
    )
    b.add_argument(
        "what",
        choices=[
            "env",
            "maps",
            "train",
            "learn",
            "contest",
            "evasion-bound",
            "sweep",
            "libraries",
            "target-terms",
        ],  # fmt: skip
    )
    b.add_argument(
        "--runs", type=Path, nargs="+", help="run folders to score (contest, target-terms)"
    )
    b.add_argument(
        "--scenario", default="paper", help="paper or occluded (train, learn, evasion-bound)"
    )
    b.add_argument(
        "--episodes",
        type=_positive,
        help="episodes per cell (contest: 100, evasion-bound: 20, target-terms: 25)",
    )
    b.add_argument(
        "--team",
        default="greedy_pursuit",
        help="scripted team (evasion-bound, target-terms; target-terms also takes self: each "
        "run's own learned team, against its target and every scripted one)",
    )
    b.add_argument(
        "--reward",
        default="run",
        help="target-terms: score each run's target by the reward it trained on (run) or by "
        "the paper's Eq. 7 with the default weights (paper)",
    )
    b.add_argument(
        "--iterations", type=_positive, default=25, help="search iterations (evasion-bound)"
    )
    b.add_argument(
        "--contact-free",
        action="store_true",
        help="only targets that keep clear of robots and obstacles (evasion-bound)",
    )
    b.add_argument(
        "--updates", type=_positive, help="timed PPO updates (train: 8; sweep: 20 per run)"
    )
    b.add_argument("--minutes", type=float, default=30.0, help="training budget (learn)")
    b.add_argument(
        "--env-steps",
        type=_positive,
        default=None,
        help="env-step budget instead (learn); per trainer (libraries: 12800)",
    )
    b.add_argument("--out", type=Path, default=Path("runs/bench-learn"), help="run folder (learn)")
    b.add_argument("--seconds", type=float, default=8.0, help="seconds per measurement")
    b.add_argument("--num-envs", type=int, default=16, help="worlds in the vector env")
    b.add_argument("--layouts", type=_positive, default=20, help="random layouts (maps)")
    b.add_argument("--poses", type=_positive, default=25, help="poses per robot and layout (maps)")
    b.add_argument("--seed", type=int, default=0)
    b.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as err:  # configuration and input errors: one clear line, no traceback
        print(f"needsrl {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
