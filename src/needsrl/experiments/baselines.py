"""``needsrl reproduce baselines``: needsrl's needs-guided independent PPO against
BenchMARL's MAPPO and IPPO on the same world and the same env-step budget (issue 11).

Design (the comparison's rules; ``baselines.md`` repeats them):

- **One setting for every method: the paper's.** Every robot learns (the target too) and
  no scripted opponent trains anyone. needsrl: the default ``TrainConfig`` with
  ``sparring_fraction=0`` (its default 0.25 would train needsrl's team against the scripted
  ``evasive``, the scoring opponent, in a quarter of its worlds; BenchMARL's never meets
  it). BenchMARL: ``make_experiment("ippo" | "mappo", env={}, model="mlp")``, one group
  per robot, maps flattened; MAPPO's critics read the global state, IPPO's the observation.
- **Each library's own recipe, on the same task.** needsrl: its defaults (3,200
  env-steps per update over 32 worlds, 3 epochs of 4 minibatches, GAE lambda 0.95, actor
  rate 1e-3, critic 1e-4, gradient clip 0.5; recurrent needs-guided networks). BenchMARL:
  its own on-policy defaults (``BENCHMARL_RECIPE``: 6,000 frames per batch over 10 worlds,
  45 epochs of 400-frame minibatches, one rate 5e-5, GAE lambda 0.9, gradient clip 5, a 256
  x 256 tanh MLP, tanh-normal actions). Shared: the world, the budget, and the discount,
  0.9, the paper's for this task, so that every method optimises the same return. No
  method is tuned. (Until 2026-12-22 BenchMARL ran at needsrl's batch shape and rate,
  ``benchmarl_batch``; at that rate, 20x its own, both IPPO and MAPPO diverged to NaN
  actions within 36 iterations, and at its own rate that shape gives it 12 optimiser steps
  a batch where its recipe takes 675. ``needsrl bench libraries`` still times that shape,
  where it measures stepping, not learning.)
- **The same env-step budget per run** (``env_steps``, default 300,000: BenchMARL is
  several times slower per env-step on a 2-core machine), seeds 0, 1, 2 by default (at
  least 2: an interval needs two).
- **Scores on opponents none of them trained against.** Each run's *final* team (the
  networks at the end of training for every method: needsrl's ``checkpoint.pt``, not the
  ``best.pt`` its default config still selects, so that no method gets a selection the
  others lack) against the scripted targets (``baselines_scores.TARGETS``), and each run's
  learned target against the scripted ``baselines_scores.TEAM``; ``episodes`` episodes
  each on needsrl's evaluation worlds (``EVAL_SEED`` on, via ``play_episodes``, mean
  actions). Per method: the mean over
  seeds, its 95% Student's t interval (``stats.t_interval``), every seed listed.
- **Learning curves** (``curves.png``): the team's return per episode (UAV + UGV) against
  env-steps, each method against its own learning target (needsrl: ``charts/team_return``;
  BenchMARL: ``tracking_team_return``). Those targets differ between methods, so the curves
  show learning; the held-out scores compare. Mean and 95% band over seeds (fig4's).

Resuming: the needsrl runs are a sweep (``OUT/needsrl``, :func:`run_sweep`: finished runs
are skipped, interrupted ones resume exactly from their checkpoints). A BenchMARL run
(``OUT/benchmarl/<method>-s<seed>``) is finished once its policies are saved
(``policies.pt``); an unfinished one restarts from scratch (its folder is emptied first:
BenchMARL's own resume is not used; :mod:`baselines_benchmarl`). A run's record
(:mod:`baselines_records`) counts as finished too, and is scored from its cached
evaluations. ``only`` trains some runs (``METHOD-sSEED`` patterns), so that a comparison
can be trained in parts. Runs train side by side on ``workers`` spawned
processes, one torch thread each; each run's evaluations are cached in its folder
(``baselines_eval.json``) while the run and the episode count stay the same.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from needsrl.configs import InputError, apply_overrides, check, load_yaml, to_dict
from needsrl.experiments.baselines_benchmarl import (
    benchmarl_finished,
    check_budget,
    train_benchmarl,
)
from needsrl.experiments.baselines_scores import (
    evaluate_benchmarl,
    evaluate_needsrl,
)
from needsrl.experiments.episodes import one_torch_thread
from needsrl.experiments.fig4 import QUICK as FIG4_QUICK
from needsrl.experiments.fig4 import read_curves
from needsrl.experiments.records import counters, has_network, is_record
from needsrl.experiments.stoppable_pool import StoppablePool
from needsrl.experiments.sweep import (
    SweepSpec,
    check_spec_file,
    match_names,
    plan,
    raise_failures,
    run_status,
    run_sweep,
)
from needsrl.training.config import TrainConfig
from needsrl.training.run_lock import in_use

METHODS = ("needsrl", "ippo", "mappo")
"""The compared methods: needsrl's trainer, then BenchMARL's algorithms."""
BENCHMARL_METHODS = ("ippo", "mappo")
DEFAULT_ENV_STEPS = 300_000
DEFAULT_SEEDS = (0, 1, 2)
NEEDSRL_BASE = {"sparring_fraction": 0.0}
"""needsrl's overrides of the default TrainConfig: pure self-play, as BenchMARL's."""


def benchmarl_batch(cfg: TrainConfig) -> dict[str, Any]:
    """BenchMARL's settings of ``cfg``'s batch shape: the same worlds, env-steps per update,
    epochs, minibatch size, discount, GAE lambda and learning rate (BenchMARL has one rate;
    needsrl's actor rate, which its encoder learns at too)."""
    return {
        "frames_per_batch": cfg.env_steps_per_update,
        "n_envs": cfg.num_envs,
        "experiment": {
            "on_policy_n_minibatch_iters": cfg.epochs,
            "on_policy_minibatch_size": cfg.env_steps_per_update // cfg.minibatches,
            "gamma": cfg.gamma,
            "lr": cfg.actor_lr,
        },
        "algorithm_overrides": {"lmbda": cfg.gae_lambda},
    }


BENCHMARL_RECIPE: dict[str, Any] = {
    "frames_per_batch": 6000,
    "n_envs": 10,
    "experiment": {
        "on_policy_n_minibatch_iters": 45,
        "on_policy_minibatch_size": 400,
        "gamma": TrainConfig().gamma,
        "lr": 5e-5,
    },
    "algorithm_overrides": {"lmbda": 0.9},
}
"""BenchMARL's own on-policy defaults (its ``base_experiment.yaml``, ``ippo.yaml`` and
``mappo.yaml``; a test checks them against the installed BenchMARL), but for the discount,
needsrl's (see the module doc). Written out, so that a run's saved settings say what it was
trained with, and a BenchMARL whose defaults changed is noticed."""
QUICK_NEEDSRL = {**FIG4_QUICK, "num_envs": 2, "rollout_steps": 20}
QUICK_ENV = {"max_steps": 20, "n_obstacles": 9}
QUICK_BATCH = benchmarl_batch(apply_overrides(TrainConfig(), QUICK_NEEDSRL))
"""``--quick``: the same pipeline on a tiny world and budget (a test of the pipeline)."""
QUICK_ENV_STEPS = 2 * 20 * 2
"""``--quick``'s env-steps per run: two updates of every method."""
QUICK_EPISODES = 2
Job = tuple[str, Callable[..., Any], tuple]
"""``(label, function, arguments)``: a training or evaluation job of the pool."""


def needsrl_spec(env_steps: int, seeds: Sequence[int], quick: bool = False) -> SweepSpec:
    """The needsrl runs: one cell (the default config, self-play), every seed."""
    base: dict[str, Any] = {"total_env_steps": env_steps, **NEEDSRL_BASE}
    if quick:
        base.update(QUICK_NEEDSRL)
    return SweepSpec(name="baselines", base=base, seeds=tuple(seeds))


def benchmarl_settings(method: str, seed: int, env_steps: int, quick: bool = False) -> dict:
    """``make_experiment``'s keyword arguments of one BenchMARL run."""
    batch = QUICK_BATCH if quick else BENCHMARL_RECIPE
    env = dict(QUICK_ENV) if quick else {}
    return {
        "algorithm": method,
        "seed": seed,
        "env_steps": env_steps,
        "env": env,
        "model": "mlp",
        **json.loads(json.dumps(batch)),
    }


def train_needsrl(spec: dict, folder: str, only: Sequence[str] = ()) -> dict[str, Any]:
    """Train (or resume) the needsrl sweep's runs (those named in ``only``; default: every
    one), one after another; a pool job."""
    rows = run_sweep(SweepSpec(**spec), folder, workers=1, progress=False, only=tuple(only))
    return {"finished": sum(r["finished"] for r in rows)}


def run_jobs(jobs: list[Job], workers: int, progress: bool = True) -> dict[str, Any]:
    """Every job's result by label, ``workers`` side by side in spawned processes (one:
    in this process, one after another). A failed job does not stop the others; then a
    bug is re-raised, and bad inputs raise one :class:`InputError` naming the jobs."""
    results: dict[str, Any] = {}
    errors: dict[str, BaseException] = {}

    def done(label: str, value: Any = None, err: BaseException | None = None) -> None:
        if isinstance(err, KeyboardInterrupt):
            raise err
        if err is not None:
            errors[label] = err
        else:
            results[label] = value
        if progress:
            print(f"baselines: {label}: {'failed: ' + str(err) if err else 'done'}", flush=True)

    if workers == 1 or len(jobs) <= 1:
        with one_torch_thread():
            for label, fn, args in jobs:
                try:
                    value = fn(*args)
                except Exception as err:
                    done(label, err=err)
                else:
                    done(label, value)
    elif jobs:
        with StoppablePool(min(workers, len(jobs))) as pool:
            futures = {pool.submit(fn, *args): label for label, fn, args in jobs}
            for future in pool.as_completed():  # Ctrl-C, or a job's: the pool stops
                err = future.exception()
                if err is None and future.result() is None:
                    continue  # never run: the pool was stopping (a KeyboardInterrupt follows)
                done(futures[future], None if err else future.result(), err)
    raise_failures(errors, len(jobs), "jobs")
    return results


def _check_args(env_steps: int, seeds: Sequence[int], workers: int, episodes: int) -> None:
    for name, value in (("env_steps", env_steps), ("workers", workers), ("episodes", episodes)):
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 1
        check(ok, name, "an integer >= 1", value)
    ok = isinstance(seeds, (tuple, list)) and len(seeds) >= 2 and len(set(seeds)) == len(seeds)
    check(ok, "seeds", "at least 2 distinct seeds (an interval needs 2; the issue asks 3)", seeds)
    for s in seeds:
        check(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0,
            "seeds",
            "integers >= 0",
            seeds,
        )


def run_names(seeds: Sequence[int]) -> dict[tuple[str, int], str]:
    """Every run's name by ``(method, seed)``: ``METHOD-sSEED`` (``--only`` matches them)."""
    return {(m, s): f"{m}-s{s}" for m in METHODS for s in seeds}


def _curve(
    run: tuple[str, int], needsrl_runs: dict[int, Path], folders: dict[tuple[str, int], Path]
) -> tuple[Any, Any]:
    """One run's team return per episode against env-steps, as trained."""
    from needsrl.experiments.baselines_records import benchmarl_curve

    method, seed = run
    if method == "needsrl":
        return read_curves(needsrl_runs[seed], ["charts/team_return"])["charts/team_return"]
    return benchmarl_curve(folders[run])


def run_baselines(
    out: str | Path,
    env_steps: int = DEFAULT_ENV_STEPS,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    workers: int = 2,
    episodes: int = 100,
    quick: bool = False,
    progress: bool = True,
    only: Sequence[str] = (),
    train: bool = True,
) -> dict[str, Any]:
    """Train every (method, seed) run not finished under ``out`` (or only those named by a
    pattern of ``only``; none if not ``train``), evaluate the finished ones, and once every
    run has finished write ``baselines.md``, ``baselines.json`` and ``curves.png`` there
    (until then, a call without ``only`` writes ``progress.md``: every finished run's
    scores, a row a run, with no statistics over seeds).

    Returns the JSON's numbers; with ``only``, or while runs are missing, ``{"finished":
    names, "missing": names}`` instead (and with ``only`` only the chosen runs are
    evaluated): so a comparison can be trained a few runs at a time, on several machines
    or sessions (its finished runs kept by ``needsrl archive``, :mod:`baselines_records`),
    and reported by a last call without ``only``."""
    from needsrl.experiments.baselines_report import write_report

    _check_args(env_steps, seeds, workers, episodes)
    seeds = tuple(seeds)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} is a file; allowed: a folder (created if missing)")
    spec = needsrl_spec(env_steps, seeds, quick)
    sweep_runs = {r.seed: r for r in plan(spec)}
    needsrl_runs = {s: out / "needsrl" / r.name for s, r in sweep_runs.items()}
    check_spec_file(out / "needsrl", spec)  # before any run trains, as every refusal here
    for s, run in needsrl_runs.items():  # what each run trained to, not what was asked of it
        if has_network(run) or is_record(run):
            budget = load_yaml(TrainConfig, run / "config.yaml").total_env_steps
            # Its budget, or less if it stopped short; not the last update's overshoot.
            check_budget(run, min(counters(run)["env_steps"], budget), env_steps)
            run_status(run, sweep_runs[s].config)  # a record short of the budget: refused
    settings = {
        (m, s): benchmarl_settings(m, s, env_steps, quick) for m in BENCHMARL_METHODS for s in seeds
    }
    folders = {(m, s): out / "benchmarl" / f"{m}-s{s}" for m, s in settings}
    names = run_names(seeds)
    chosen = match_names(list(names.values()), only, "the comparison") if train else set()
    needsrl_chosen = [sweep_runs[s].name for s in seeds if names["needsrl", s] in chosen]
    jobs: list[Job] = []
    if needsrl_chosen:
        args = (to_dict(spec), str(out / "needsrl"), needsrl_chosen)
        jobs.append(("needsrl (every seed)" if not only else "needsrl", train_needsrl, args))
    held = [names[k] for k in settings if names[k] in chosen and in_use(folders[k])]
    if held and progress:
        print(f"baselines: {', '.join(held)}: trained by another process, left to it")
    jobs += [
        (f"{m} seed {s}", train_benchmarl, (str(folders[m, s]), settings[m, s]))
        for m, s in settings
        if names[m, s] in chosen
        and names[m, s] not in held
        and not benchmarl_finished(folders[m, s], settings[m, s])
    ]
    run_jobs(jobs, workers, progress)
    finished = {(m, s) for m, s in settings if benchmarl_finished(folders[m, s], settings[m, s])}
    finished |= {
        ("needsrl", s) for s, r in sweep_runs.items() if run_status(needsrl_runs[s], r.config)[1]
    }
    # With --only, the chosen runs alone: another lane evaluates its own runs.
    scored = {k for k in finished if not only or names[k] in chosen}
    evals: list[Job] = [
        (f"needsrl {s}", evaluate_needsrl, (str(r), episodes))
        for s, r in needsrl_runs.items()
        if ("needsrl", s) in scored
    ]
    evals += [
        (f"{m} {s}", evaluate_benchmarl, (str(folders[m, s]), episodes))
        for m, s in folders
        if (m, s) in scored
    ]
    records = run_jobs(evals, workers, progress=False)  # cached in each run's folder
    if only or len(finished) < len(names):
        if not only and finished:  # what is in so far, a row a run: no statistics yet
            from needsrl.experiments.baselines_report import write_progress

            done = sorted(finished, key=lambda k: (METHODS.index(k[0]), k[1]))
            write_progress(
                out,
                {names[k]: records[f"{k[0]} {k[1]}"] for k in done},
                {names[k]: _curve(k, needsrl_runs, folders) for k in done},
                sorted(names[k] for k in set(names) - finished),
            )
        return {
            "finished": sorted(names[k] for k in finished),
            "missing": sorted(names[k] for k in set(names) - finished),
        }
    runs = {m: [records[f"{m} {s}"] for s in seeds] for m in METHODS}
    curves = {m: [_curve((m, s), needsrl_runs, folders) for s in seeds] for m in METHODS}
    paths = {"needsrl": [str(r) for r in needsrl_runs.values()]}
    paths.update({m: [str(folders[m, s]) for s in seeds] for m in BENCHMARL_METHODS})
    setting = {
        "env_steps": env_steps,
        "seeds": list(seeds),
        "episodes": episodes,
        "quick": quick,
        "needsrl": spec.base,
        "benchmarl": {
            k: v
            for k, v in settings[BENCHMARL_METHODS[0], seeds[0]].items()
            if k not in ("algorithm", "seed")
        },
    }
    return write_report(out, setting, runs, paths, curves)
