"""``needsrl sweep``, ``needsrl reproduce fig3|fig4|baselines``, ``needsrl crossplay`` and
``needsrl archive|restore``: many runs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from needsrl.cli.common import positive
from needsrl.configs import InputError


def cmd_sweep(args: argparse.Namespace) -> int:
    from needsrl.experiments.sweep import SUMMARY_FILE, run_sweep

    rows = run_sweep(
        args.spec,
        args.out,
        workers=args.workers,
        backend=args.backend,
        progress=not args.quiet,
        only=args.only or (),
    )
    done = sum(r["finished"] for r in rows)
    print(f"sweep {args.out}: {done} of {len(rows)} runs finished; {args.out / SUMMARY_FILE}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.overrides and args.figure != "fig4":
        raise InputError(
            f"reproduce {args.figure}: got config overrides {args.overrides}; allowed: "
            "only with fig4 (fig3 reads the fig4 runs' own configs)"
            if args.figure == "fig3"
            else f"reproduce {args.figure}: got config overrides {args.overrides}; allowed: "
            "only with fig4 (the baselines' settings are fixed, for a fair comparison)"
        )
    if args.figure == "baselines":
        return cmd_baselines(args)
    if args.only:
        raise InputError(f"reproduce {args.figure}: got --only; allowed: only with baselines")
    if args.figure == "fig4":
        from needsrl.configs import parse_cli_overrides
        from needsrl.experiments.fig4 import QUICK_ENV_STEPS, run_fig4

        steps = args.env_steps or (QUICK_ENV_STEPS if args.quick else None)
        result = run_fig4(
            args.out,
            seeds=5 if args.seeds is None else args.seeds,
            episodes=args.episodes or 100,
            scenario=args.scenario,
            workers=args.workers,
            backend=args.backend,
            quick=args.quick,
            progress=not args.quiet,
            overrides=parse_cli_overrides(args.overrides),
            train=not args.no_train,
            **({"env_steps": steps} if steps else {}),
        )
        print((args.out / "claims.md").read_text())
        print(
            f"{args.out}: fig4a.png, fig4b.png, fig4c.png, claims.md, claims.json, scores.md, "
            "predictors.md, fig4.json"
        )
        print(f"All-Needs' curve over the last quarter: {result['flattening']}")
        return 0
    from needsrl.experiments.fig3 import all_needs_runs, run_fig3

    if args.no_train:
        raise InputError("reproduce fig3: got --no-train; allowed: only with fig4")
    if args.runs and args.sweep:
        raise InputError("reproduce fig3: --runs or --sweep, not both")
    if not (args.runs or args.sweep):
        raise InputError(
            "reproduce fig3: --runs RUN ... (All-Needs run folders) or --sweep OUT (a fig4 "
            "folder: its All-Needs runs)"
        )
    runs = args.runs or all_needs_runs(args.sweep / "runs")
    run_fig3(
        runs, args.out, episodes=args.episodes or 20, quick=args.quick, progress=not args.quiet
    )
    print((args.out / "fig3.md").read_text())
    print(f"{args.out}: fig3a.png, fig3b.png, fig3.md, fig3.json")
    return 0


def cmd_baselines(args: argparse.Namespace) -> int:
    from needsrl.experiments.baselines import (
        DEFAULT_ENV_STEPS,
        DEFAULT_SEEDS,
        QUICK_ENV_STEPS,
        QUICK_EPISODES,
        run_baselines,
    )
    from needsrl.experiments.baselines_report import PROGRESS_FILE

    given = {
        "--scenario": args.scenario != "paper",
        "--backend": args.backend != "local",
        "--sweep": args.sweep is not None,
        "--runs": args.runs is not None,
    }
    if any(given.values()):
        others = ", ".join(k for k, v in given.items() if v)
        raise InputError(
            f"reproduce baselines: got {others}, options of fig3 / fig4; allowed: --out, "
            "--env-steps, --seeds, --workers, --episodes, --quick, --only, --no-train, --quiet"
        )
    if args.only and args.no_train:
        raise InputError("reproduce baselines: --only trains runs, --no-train none; not both")
    seeds = len(DEFAULT_SEEDS) if args.seeds is None else args.seeds
    if seeds < 2:
        raise InputError(f"--seeds: got {seeds}; allowed: an integer >= 2 (intervals need 2)")
    default_steps, default_episodes = (
        (QUICK_ENV_STEPS, QUICK_EPISODES) if args.quick else (DEFAULT_ENV_STEPS, 100)
    )
    result = run_baselines(
        args.out,
        env_steps=args.env_steps or default_steps,
        seeds=tuple(range(seeds)),
        workers=args.workers or 2,
        episodes=args.episodes or default_episodes,
        quick=args.quick,
        progress=not args.quiet,
        only=args.only or (),
        train=not args.no_train,
    )
    if "missing" in result:
        done, missing = len(result["finished"]), result["missing"]
        wait = f"the report waits for {', '.join(missing)}" if missing else "every run is in"
        print(f"{args.out}: {done} of {done + len(missing)} runs finished; {wait}")
        if missing and not args.only and done:
            print(f"The finished runs' scores: {args.out / PROGRESS_FILE}")
        if not missing:
            print("The report: the same command with --no-train instead of --only.")
        return 0
    print((args.out / "baselines.md").read_text())
    print(f"{args.out}: baselines.md, baselines.json, curves.png")
    return 0


def cmd_crossplay(args: argparse.Namespace) -> int:
    from needsrl.experiments.crossplay import run_crossplay

    print(run_crossplay(args.sweep, episodes=args.episodes, progress=not args.quiet))
    print(f"\n{args.sweep / 'crossplay.md'}, {args.sweep / 'crossplay.png'}")
    return 0


def cmd_archive(args: argparse.Namespace) -> int:
    from needsrl.experiments.baselines_records import archive_comparison, is_comparison
    from needsrl.experiments.records import archive_sweep

    comparison = is_comparison(args.sweep)  # reproduce baselines' folder, or a sweep's
    done = (archive_comparison if comparison else archive_sweep)(args.sweep, args.out)
    if not done["archived"]:  # then nothing is written: a record of nothing
        kind = "finished and evaluated" if comparison else "finished"
        print(f"{args.out}: nothing written, {args.sweep} has no {kind} run")
        if not done["uncached"]:
            return 0
    else:
        print(f"{args.out}: records of {len(done['archived'])} finished runs of {args.sweep}")
    what, then = (
        ("evaluations", "reproduce baselines --out ... --no-train")
        if comparison
        else ("Fig. 4 caches", "reproduce fig4 --out ... --no-train")
    )
    for name in done["archived"]:
        print(f"  {name}" + (f"  (no {what} yet)" if name in done["uncached"] else ""))
    if comparison and done["uncached"]:
        print(f"  left out, no {what} yet: {', '.join(done['uncached'])}")
    if done["uncached"]:
        print(
            f"Runs without {what} cannot be scored once their networks are gone: run "
            f"`needsrl {then}` on {args.sweep} first, then archive again."
        )
    return 0


def cmd_restore(args: argparse.Namespace) -> int:
    from needsrl.experiments.baselines_records import is_comparison, restore_comparison
    from needsrl.experiments.records import restore_records

    restore = restore_comparison if is_comparison(args.records) else restore_records
    done = restore(args.records, args.into)
    print(f"{args.into}: {len(done['restored'])} runs restored from {args.records}")
    if done["kept"]:
        print(f"  kept as they were (a run folder is there): {', '.join(done['kept'])}")
    return 0


def add_experiment_commands(sub: Any) -> None:
    """Add sweep, reproduce and crossplay to the parser's subcommands ``sub``."""
    s = sub.add_parser(
        "sweep", help="train a grid of config values x seeds, resumable, on a process pool or Ray"
    )
    s.add_argument("spec", type=Path, help="the sweep as YAML: base, grid, seeds (and a name)")
    s.add_argument("--out", type=Path, required=True, help="sweep folder: one run folder per run")
    s.add_argument(
        "--workers", type=positive, help="runs side by side (default: the machine's cores)"
    )
    s.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help='local: a process pool; ray: Ray tasks at RAY_ADDRESS or a local instance (pip install -e ".[ray]")',
    )
    s.add_argument(
        "--only",
        nargs="+",
        action="extend",
        metavar="PATTERN",
        help="train only the runs whose names match a pattern (e.g. 'needs_mode=all-*'; "
        "after the spec, or once per pattern)",
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep)

    r = sub.add_parser(
        "reproduce",
        help="the paper's Fig. 3 or Fig. 4 over seeds, with its claims; or baselines: "
        "needsrl against BenchMARL's IPPO and MAPPO",
    )
    r.add_argument("figure", choices=["fig3", "fig4", "baselines"])
    r.add_argument(
        "--set",
        dest="overrides",
        nargs="+",
        default=[],
        metavar="key=value",
        help="fig4: config fields for every run (e.g. --set target_agent.actor_mean=linear)",
    )
    r.add_argument(
        "--out",
        type=Path,
        required=True,
        help="folder of the figures (and fig4's or baselines' runs)",
    )
    r.add_argument(
        "--seeds", type=int, help="seeds per variant (fig4: 5) or per method (baselines: 3)"
    )
    r.add_argument(
        "--env-steps", type=positive, help="env-steps per run (fig4: 2M; baselines: 300k)"
    )
    r.add_argument(
        "--episodes",
        type=positive,
        help="evaluation episodes (fig4, baselines: 100 per opponent; fig3: 20 per cell)",
    )
    r.add_argument("--scenario", default="paper", help="paper or occluded (fig4)")
    r.add_argument(
        "--workers", type=positive, help="runs side by side (fig4: the cores; baselines: 2)"
    )
    r.add_argument("--backend", choices=["local", "ray"], default="local", help="fig4's sweep")
    r.add_argument("--sweep", type=Path, help="fig3: a fig4 folder whose All-Needs runs to use")
    r.add_argument("--runs", type=Path, nargs="+", help="fig3: All-Needs run folders")
    r.add_argument("--quick", action="store_true", help="the same pipeline on a tiny budget")
    r.add_argument(
        "--no-train",
        action="store_true",
        help="fig4: train nothing; draw from the runs (or records) finished so far; "
        "baselines: evaluate the finished runs, report once all are",
    )
    r.add_argument(
        "--only",
        nargs="+",
        metavar="PATTERN",
        help="baselines: train only these runs (shell patterns over METHOD-sSEED, e.g. "
        "ippo-s0 'needsrl-*')",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.set_defaults(func=cmd_reproduce)

    a = sub.add_parser(
        "archive",
        help="a sweep's finished runs without their checkpoints (records small enough for "
        "git); copied back into a sweep folder they count as finished",
    )
    a.add_argument(
        "sweep",
        type=Path,
        help="a sweep folder (e.g. results/fig4/runs) or a `reproduce baselines` folder",
    )
    a.add_argument("--out", type=Path, required=True, help="folder of the records")
    a.set_defaults(func=cmd_archive)

    b = sub.add_parser(
        "restore", help="copy a sweep's records into a sweep folder, where they count as finished"
    )
    b.add_argument("records", type=Path, help="a folder `needsrl archive` wrote")
    b.add_argument(
        "--into",
        type=Path,
        required=True,
        help="the sweep (or baselines comparison) folder, made if missing",
    )
    b.set_defaults(func=cmd_restore)

    x = sub.add_parser(
        "crossplay", help="every run's team against every run's target in a sweep folder"
    )
    x.add_argument("sweep", type=Path, help="a sweep's out folder (run folders NAME-sSEED)")
    x.add_argument("--episodes", type=positive, default=100, help="episodes per pair")
    x.add_argument("--quiet", action="store_true", help="no progress bar")
    x.set_defaults(func=cmd_crossplay)
