"""Sweeps: a grid over config fields crossed with seeds, each run an ordinary run folder.

``needsrl sweep SPEC.yaml --out OUT`` trains every run in ``OUT/<cell>-s<seed>``, keeps the
spec in ``OUT/sweep.yaml`` and every run's last metrics in ``OUT/summary.jsonl``. Running it
again skips finished runs and resumes interrupted ones from their checkpoints (the
trainer's own exact resume); a spec that changed is refused by name, as a resumed run's
config is, except that seeds may be added after the saved ones (no finished run changes).
``--only PATTERN`` trains just the runs whose names match (a shell-style pattern), so a
sweep can be split between machines or its most wanted runs trained first. Every run's
config is built before any run starts, so a bad value stops the sweep before it trains
anything.
"""

from __future__ import annotations

import fnmatch
import hashlib
import itertools
import json
import os
import re
import signal
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from needsrl.configs import (
    InputError,
    apply_overrides,
    check,
    load_yaml,
    save_yaml,
    to_dict,
)
from needsrl.experiments.records import check_record, has_network, is_record
from needsrl.experiments.sweep_backends import BACKENDS, Job, is_finished, run_jobs
from needsrl.experiments.sweep_progress import SweepProgress, summary_rows, write_summary
from needsrl.training.checkpoint import config_differences, read_resume
from needsrl.training.config import RESUMABLE, TrainConfig
from needsrl.training.run_lock import in_use

SPEC_FILE = "sweep.yaml"
"""The spec a sweep folder was made with."""
SUMMARY_FILE = "summary.jsonl"
"""One line per run: its cell, seed, grid values, env-steps and last metrics record."""
FORCED = {"torch_threads": 1}
"""Overrides of every run: K runs side by side on K cores, one torch thread each."""
MAX_NAME = 120
"""Longest cell name kept as it is; a longer one is cut and given a hash of the whole."""
_UNSAFE = re.compile(r"[^A-Za-z0-9._=,+-]")


@dataclass(frozen=True)
class SweepSpec:
    """A sweep as written in its YAML file; saved as sweep.yaml in the sweep folder."""

    name: str | None = None
    """A label of the sweep (kept in summary.jsonl)."""
    base: dict[str, Any] = field(default_factory=dict)
    """Overrides of every run, as ``needsrl train key=value`` takes them (dotted keys such as ``env.scenario``)."""
    grid: dict[str, list[Any]] = field(default_factory=dict)
    """Field -> values; the cells are the cartesian product of these lists (empty: one cell, ``base``)."""
    seeds: tuple[int, ...] = ()
    """The seeds (TrainConfig.seed) each cell runs with: one run per cell and seed."""

    def __post_init__(self) -> None:
        check(isinstance(self.base, dict), "base", "a mapping of config overrides", self.base)
        check(isinstance(self.grid, dict), "grid", "a mapping field -> list of values", self.grid)
        for key, values in self.grid.items():
            check(
                isinstance(values, list) and len(values) > 0,
                f"grid.{key}",
                "a non-empty list of values",
                values,
            )
            check(
                len({json.dumps(v, sort_keys=True, default=str) for v in values}) == len(values),
                f"grid.{key}",
                "distinct values",
                values,
            )
            check(key not in self.base, f"grid.{key}", "a field of grid or of base, not both", key)
        for key in ("seed", *FORCED):
            where = "seeds" if key == "seed" else "the sweep (one torch thread per run)"
            for part in ("base", "grid"):
                check(key not in getattr(self, part), f"{part}.{key}", f"set by {where}", key)
        seeds = self.seeds
        ok = isinstance(seeds, (tuple, list)) and len(seeds) > 0
        check(ok, "seeds", "a non-empty list of integers >= 0", seeds)
        for i, s in enumerate(seeds):
            ok = isinstance(s, int) and not isinstance(s, bool) and s >= 0
            check(ok, f"seeds[{i}]", "an integer >= 0", s)
        check(len(set(seeds)) == len(seeds), "seeds", "distinct integers", list(seeds))
        check(self.name is None or isinstance(self.name, str), "name", "a string", self.name)


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: a cell of the grid with one seed."""

    name: str
    """The run's folder name: ``<cell>-s<seed>``."""
    cell: str
    """The cell's name, made from its grid values."""
    seed: int
    """The run's seed."""
    values: dict[str, Any]
    """The cell's grid values (field -> value)."""
    config: TrainConfig
    """The run's resolved config."""


def load_spec(path: str | Path) -> SweepSpec:
    """A sweep spec from YAML (a safe loader); errors name the file and the field."""
    if not Path(path).is_file():
        raise InputError(f"{path}: no sweep spec there (expected a YAML file)")
    return load_yaml(SweepSpec, path)


def _text(value: Any) -> str:
    """A grid value as it reads in a folder name (YAML's spelling of true, false, null)."""
    if isinstance(value, (list, tuple)):
        return "_".join(_text(v) for v in value)
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True)


def cell_name(values: dict[str, Any]) -> str:
    """A readable, deterministic folder name for a cell, e.g. ``needs_mode=own,ent_coef=0.01``.

    Each field is named by its last dotted part unless two grid fields share it; characters
    other than letters, digits and ``._=,+-`` become ``_``.
    """
    if not values:
        return "base"
    last = [k.rsplit(".", 1)[-1] for k in values]
    keys = [s if last.count(s) == 1 else k for s, k in zip(last, values, strict=True)]
    parts = [f"{k}={_text(v)}" for k, v in zip(keys, values.values(), strict=True)]
    name = _UNSAFE.sub("_", ",".join(parts))
    if len(name) > MAX_NAME:  # a folder name has at most 255 bytes
        name = f"{name[:MAX_NAME]}+{hashlib.sha1(name.encode()).hexdigest()[:8]}"
    return name


def plan(spec: SweepSpec, source: str | Path = "spec") -> list[SweepRun]:
    """Every run of ``spec`` with its resolved config, cell by cell; a bad override, a
    field TrainConfig lacks or two cells of one name raise :class:`InputError`."""
    cells: dict[str, dict[str, Any]] = {}
    for combo in itertools.product(*spec.grid.values()):  # every name first: a clash is
        values = dict(zip(spec.grid, combo, strict=True))  # the spec's fault, not a value's
        cell = cell_name(values)
        if cell in cells:
            raise InputError(
                f"{source}: grid: cells {cells[cell]} and {values} are both named {cell!r}; "
                "allowed: values that differ in letters, digits or ._=,+-"
            )
        cells[cell] = values
    runs: list[SweepRun] = []
    # Seed by seed, every cell of a seed before the next seed: a sweep cut short holds whole
    # comparisons (every variant at the same seeds), not every seed of the first cells.
    for seed in spec.seeds:
        for cell, values in cells.items():
            overrides = {**spec.base, **values, "seed": seed, **FORCED}
            try:
                config = apply_overrides(TrainConfig(), overrides)
            except InputError as err:
                raise InputError(f"{source}: cell {cell}: {err}") from None
            runs.append(SweepRun(f"{cell}-s{seed}", cell, seed, values, config))
    return runs


def check_spec_file(out: Path, spec: SweepSpec) -> None:
    """Refuse a sweep folder made with another spec, naming the keys that differ; only the
    base's resumable fields (``RESUMABLE``) may change, as on ``needsrl train --resume``,
    and seeds may be appended to the saved ones (their runs are new; none already trained
    changes)."""
    path = out / SPEC_FILE
    if path.exists():
        saved = load_yaml(SweepSpec, path)
        diff = config_differences(to_dict(saved), to_dict(spec))
        grown = tuple(spec.seeds[: len(saved.seeds)]) == tuple(saved.seeds)
        allowed = {f"base.{k}" for k in RESUMABLE} | ({"seeds"} if grown else set())
        refused = [d for d in diff if d not in allowed]
        if refused:
            may = ", ".join(f"base.{k}" for k in RESUMABLE)
            raise InputError(
                f"{out}: the spec differs from its {SPEC_FILE} in {', '.join(refused)}; "
                f"only {may} may change, and seeds may be added after {list(saved.seeds)}: "
                "use a new --out for another sweep (or --only to train some of its runs)"
            )


def run_status(folder: Path, config: TrainConfig) -> tuple[int, bool]:
    """``(env-steps, finished)`` of a run folder, from its checkpoint, or from its record
    when only that is left (:mod:`needsrl.experiments.records`); either is checked against
    ``config`` first. A folder with neither is at 0 env-steps. A record short of
    ``config``'s budget is refused: it has no networks to train on."""
    if has_network(folder):
        counters = read_resume(folder, config)["counters"]
    elif is_record(folder):
        counters = check_record(folder, config, "the sweep's config")["counters"]
        if not is_finished(config, counters):
            raise InputError(
                f"{folder}: a run record at {counters['env_steps']} of "
                f"{config.total_env_steps} env-steps cannot train on (it keeps no networks); "
                "restore its run folder, keep the budget it finished, or delete the record "
                "to train the run again"
            )
    else:
        return 0, False
    return int(counters["env_steps"]), is_finished(config, counters)


def save_spec(spec: SweepSpec, out: Path) -> None:
    """Save ``spec`` as the sweep folder's spec, unless the saved one has every seed of it
    and more (another sweep of the folder added seeds after this one checked it)."""
    out.mkdir(parents=True, exist_ok=True)
    if not has_more_seeds(out / SPEC_FILE, spec):
        save_yaml(spec, out / SPEC_FILE)


def has_more_seeds(path: Path, spec: SweepSpec) -> bool:
    """Whether the saved spec at ``path`` has every seed of ``spec`` and more: another
    sweep of the folder added seeds after this one checked it, and keeps its record."""
    if not path.exists():
        return False
    saved = tuple(load_yaml(SweepSpec, path).seeds)
    return len(saved) > len(spec.seeds) and saved[: len(spec.seeds)] == tuple(spec.seeds)


def select(runs: list[SweepRun], only: tuple[str, ...] | list[str]) -> set[str]:
    """The names of the runs that match any of the shell-style patterns ``only`` (every
    run if none); a pattern that matches no run is refused, naming the runs there are."""
    return match_names([run.name for run in runs], only, "the sweep")


def match_names(names: list[str], only: Sequence[str], of: str) -> set[str]:
    """The ``names`` that match any of the shell-style patterns ``only`` (every name if
    none); a pattern that matches none is refused, naming the runs of ``of`` there are."""
    if not only:
        return set(names)
    chosen: set[str] = set()
    for pattern in only:
        hits = fnmatch.filter(names, pattern)
        if not hits:
            raise InputError(
                f"--only: {pattern!r} matches no run of {of}; allowed: "
                f"shell-style patterns over its runs {names}"
            )
        chosen.update(hits)
    return chosen


def run_sweep(
    spec: SweepSpec | str | Path,
    out: str | Path,
    workers: int | None = None,
    backend: str = "local",
    progress: bool = True,
    only: tuple[str, ...] | list[str] = (),
) -> list[dict[str, Any]]:
    """Train every run of ``spec`` not yet finished in ``out`` (``workers`` side by side,
    default the machine's cores), or only those whose names match a pattern of ``only``;
    returns the summary rows of every run (also in summary.jsonl).

    A run that fails does not stop the others; afterwards a bad input among them raises
    :class:`InputError` naming the runs, and any other exception is re-raised as it is.
    A run that another process is training (its folder locked: ``training.run_lock``) is
    left to that process, so two sweeps of one folder share its runs.
    """
    source = spec if not isinstance(spec, SweepSpec) else "spec"
    spec = spec if isinstance(spec, SweepSpec) else load_spec(spec)
    check(backend in BACKENDS, "--backend", f"one of {BACKENDS}", backend)
    workers = workers or os.cpu_count() or 1
    check(isinstance(workers, int) and workers >= 1, "--workers", "an integer >= 1", workers)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} is a file; allowed: a sweep folder (created if missing)")
    runs = plan(spec, source)
    chosen = select(runs, only)
    check_spec_file(out, spec)
    steps, done, jobs = {}, set(), []
    for run in runs:  # every checkpoint is checked against its run's config before training
        folder = out / run.name
        saved = has_network(folder)
        steps[run.name], finished = run_status(folder, run.config)
        if finished:
            done.add(run.name)
        elif run.name not in chosen or in_use(folder):
            continue  # not asked for, or another sweep or trainer has it
        else:
            jobs.append(Job(run.name, folder, run.config, resume=saved))
    save_spec(spec, out)  # only once nothing refuses the sweep (a resumable field of the
    # base may have changed)
    workers = min(workers, max(len(jobs), 1))
    mine = {job.name for job in jobs} | done
    bar = SweepProgress(out, [r for r in runs if r.name in mine], steps, done, workers)
    errors: dict[str, BaseException] = {}
    summary = out / SUMMARY_FILE

    def report(job: Job, result: dict[str, Any] | None, err: BaseException | None) -> None:
        if err is not None:
            errors[job.name] = err
        if result is None:
            bar.end(job.name, None, False)
        elif not result.get("elsewhere"):  # a run another process took is its to report
            bar.end(job.name, result["env_steps"], result["finished"])
        write_summary(summary, summary_rows(out, spec, runs, bar, errors))

    write_summary(summary, summary_rows(out, spec, runs, bar, errors))
    bar.start(progress, f"sweep {spec.name or out.name}")
    # A shell starts a background job with SIGINT ignored; the sweep still wants it (to stop
    # after the running runs' updates), so it takes Python's own handler while it runs.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        run_jobs(jobs, backend, workers, report)
    finally:
        signal.signal(signal.SIGINT, previous)
        bar.close()
        # Also after a stop: a run stopped by a second Ctrl-C was never reported.
        rows = summary_rows(out, spec, runs, bar, errors)
        write_summary(summary, rows)
    raise_failures(errors, len(jobs), "runs")
    return rows


def raise_failures(errors: dict[str, BaseException], total: int, what: str) -> None:
    """After every job ran: re-raise the first bug (keeping its traceback), else one
    :class:`InputError` naming each job refused for bad input."""
    bugs = [e for e in errors.values() if not isinstance(e, InputError)]
    if bugs:
        raise bugs[0]
    if errors:
        failed = "; ".join(f"{name}: {err}" for name, err in errors.items())
        raise InputError(f"{len(errors)} of {total} {what} failed: {failed}")
