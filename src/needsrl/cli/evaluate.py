"""``needsrl evaluate``: a trained run, or a scripted team against a scripted target, over
the evaluation episodes."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from needsrl.cli.common import non_negative as _non_negative
from needsrl.cli.common import positive as _positive
from needsrl.configs import InputError, apply_overrides, parse_cli_overrides
from needsrl.policies import TEAM_POLICIES
from needsrl.world.config import EnvConfig


def cmd_evaluate(args: argparse.Namespace) -> int:
    from needsrl.experiments.evaluate import EVAL_SEED, evaluate_run, evaluate_scripted

    seed = EVAL_SEED if args.seed is None else args.seed
    if args.per_episode and not args.json:
        raise InputError("--per-episode: allowed only with --json")
    overrides = parse_cli_overrides(args.env or [])
    if args.run is None:  # scripted against scripted: the baselines
        if args.team == "self" or args.target == "self":
            raise InputError(
                "run: required unless both --team and --target name scripted policies "
                "(e.g. --team greedy_pursuit --target evasive)"
            )
        if args.fix_own or args.fix_others or args.checkpoint != "last" or args.target_from:
            raise InputError(
                "--fix-own, --fix-others, --checkpoint and --target-from: allowed only with a run"
            )
        config = apply_overrides(EnvConfig(), overrides) if overrides else EnvConfig()
        results = [
            evaluate_scripted(
                args.team,
                args.target,
                args.episodes,
                config,
                seed=seed,
                per_episode=args.per_episode,
            )
        ]
        for r in results:
            r.update(run="scripted", checkpoint="-", update="-", actions="scripted")
            r.update(fix_own=None, fix_others=None, env_overrides=overrides)
    else:
        results = [
            evaluate_run(
                args.run,
                args.episodes,
                args.target,
                sampled=mode == "sampled",
                checkpoint=args.checkpoint,
                fix_own=args.fix_own,
                fix_others=args.fix_others,
                team=args.team,
                env_overrides=overrides,
                target_from=args.target_from,
                seed=seed,
                per_episode=args.per_episode,
            )
            for mode in (["mean", "sampled"] if args.actions == "both" else [args.actions])
        ]
    if args.json:
        print(json.dumps(results if len(results) > 1 else results[0], indent=2))
    else:
        for r in results:
            fixed = "".join(
                f", {k.replace('_', ' ')} {v}" for k in ("fix_own", "fix_others") if (v := r[k])
            )
            world = "".join(f" {k}={v}" for k, v in r["env_overrides"].items())
            print(
                f"{r['run']} ({r['checkpoint']}: update {r['update']}): team {r['team']} vs "
                f"target {r['target']} ({r['actions']} actions{fixed}, {r['episodes']} "
                f"episodes from seed {r['seed']}{', world' + world if world else ''}): success "
                f"{r['success_rate']:.2f}, tracked {r['tracked_fraction']:.3f}, team return "
                f"{r['team_return']:.1f} ("
                + ", ".join(f"{k} {v:.1f}" for k, v in r["team_terms"].items())
                + "), in view of "
                + " / ".join(f"{a} {v:.3f}" for a, v in r["in_view_fraction"].items())
            )
    return 0


def add_evaluate_command(sub: Any) -> None:
    """Add ``evaluate`` to the parser's subcommands ``sub``."""
    e = sub.add_parser(
        "evaluate", help="success rate of a trained team (or target) over 100-step episodes"
    )
    e.add_argument(
        "run", type=Path, nargs="?", help="run folder (omit for a scripted team vs target)"
    )
    e.add_argument(
        "--team",
        default="self",
        help="self (the run's team) or a scripted team "
        f"({', '.join((*TEAM_POLICIES, 'random', 'static'))}) against the run's trained target",
    )
    e.add_argument(
        "--env",
        nargs="+",
        metavar="key=value",
        help="world overrides for this evaluation only, e.g. n_obstacles=28 arena_size=60",
    )
    e.add_argument("--episodes", type=_positive, default=100)
    e.add_argument(
        "--seed",
        type=_non_negative,
        help="seed of the first episode (default: EVAL_SEED of needsrl.experiments.evaluate, "
        "the contest's); the episodes are seeds SEED to SEED+EPISODES-1, refused where they "
        "overlap the run's training or validation worlds",
    )
    e.add_argument("--target", default="self", help="self (the run's target) or a scripted policy")
    e.add_argument(
        "--target-from",
        type=Path,
        metavar="OTHER_RUN",
        help="cross-play: the run's team against OTHER_RUN's trained target",
    )
    e.add_argument("--actions", choices=["mean", "sampled", "both"], default="both")
    e.add_argument(
        "--checkpoint",
        choices=["last", "best"],
        default="last",
        help="last (checkpoint.pt) or best (best.pt: the peak on held-out validation worlds)",
    )
    e.add_argument(
        "--fix-own",
        metavar="E,R,G",
        help="fix the team's own need shares in its decision input (Fig. 3b)",
    )
    e.add_argument(
        "--fix-others",
        metavar="E,R,G",
        help="fix the team's predicted target need shares in its decision input (Fig. 3a)",
    )
    e.add_argument("--json", action="store_true", help="print JSON")
    e.add_argument(
        "--per-episode",
        action="store_true",
        help="with --json: each episode's success, tracked fraction and team return as well "
        "(for paired comparisons, scripts/paired_episodes.py)",
    )
    e.set_defaults(func=cmd_evaluate)
