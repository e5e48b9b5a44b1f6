"""Run records: a finished run without its checkpoints, small enough to keep in git.

Some machines do not keep run folders (a CI runner, a spot instance, or this project's own
sessions, whose files end with them), and a sweep of 2M-env-step runs can outlast one
machine. A *record* is what a finished run needs to count in a sweep's figures without its
networks:

- ``config.yaml`` as trained, and ``record.json``: the record format, the config and the
  final counters (what makes ``needsrl sweep`` count the run finished);
- ``metrics.jsonl.gz``: the metrics log, gzipped, every value to 6 significant digits and
  without the machine's timings (``perf/*``): a third of the exact log's gzipped size, and
  nothing a figure reads changes beyond its 6th digit;
- the experiments' per-run caches (``CACHES``: Fig. 4's evaluations and its 4b frame, the
  baselines comparison's evaluations, ``bench contest``'s scores).

``needsrl archive SWEEP --out DIR`` writes one per finished run of a sweep folder, beside
the sweep's spec; ``needsrl restore DIR --into SWEEP`` copies them into a sweep folder on
another machine, where they are finished runs: ``needsrl sweep`` trains only what they
lack, and ``reproduce fig4`` draws them from their caches. Whatever needs a network
(another opponent, Fig. 3, crossplay, render, a resume or a larger budget) needs the run
folder itself, and says so.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import shutil
from pathlib import Path
from typing import Any

from needsrl.configs import InputError, load_yaml, to_dict, write_atomic

RECORD_FILE = "record.json"
METRICS_GZ = "metrics.jsonl.gz"
FIG4_CACHES = ("fig4_eval.json", "fig4b_frame.npz")
CONTEST_FILE = "contest.json"
CACHES = (*FIG4_CACHES, "baselines_eval.json", CONTEST_FILE)
"""The per-run caches of the experiments that a record keeps (Fig. 4's evaluations and 4b
frame; the baselines comparison's evaluations, ``baselines_scores.EVAL_FILE``; the scores
of ``needsrl bench contest``, ``CONTEST_FILE``)."""
RECORD_FORMAT = 1
"""The layout of a record: records hold no networks, so a new needsrl version reads an old
record while this stays the same (a checkpoint, by contrast, is tied to its version)."""


def is_record(folder: str | Path) -> bool:
    """Whether ``folder`` is a run record: a record file and no checkpoint beside it."""
    folder = Path(folder)
    return (folder / RECORD_FILE).exists() and not has_network(folder)


def has_network(folder: str | Path) -> bool:
    """Whether the run folder holds its checkpoint (a record alone does not)."""
    return (Path(folder) / "checkpoint.pt").exists()


def read_record(folder: str | Path) -> dict[str, Any] | None:
    """The record of a run folder (None if it has none); a torn or foreign file is refused
    by name, as is a record whose metrics log is missing."""
    folder = Path(folder)
    path = folder / RECORD_FILE
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if record["format"] != RECORD_FORMAT:
            raise ValueError(f"format {record['format']}, this needsrl reads {RECORD_FORMAT}")
        if not isinstance(record["config"], dict):
            raise TypeError("its config is not a mapping")
        int(record["counters"]["env_steps"])
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: not a run record ({err}); archive the run again") from err
    if not (folder / METRICS_GZ).exists():
        raise InputError(f"{folder}: a run record without its {METRICS_GZ}; copy it whole")
    return record


def check_record(folder: str | Path, config: Any, against: str) -> dict[str, Any]:
    """The record of ``folder``, refused unless it was written for ``config`` (``against``
    names where that came from) but for the fields a resume may change."""
    from needsrl import __version__
    from needsrl.training.checkpoint import check_belongs
    from needsrl.training.config import RESUMABLE

    record = read_record(folder)
    if record is None:
        raise InputError(f"{folder}: no {RECORD_FILE}; allowed: a folder `needsrl archive` wrote")
    if (Path(folder) / "metrics.jsonl").exists():  # a run trained into a record's folder
        raise InputError(
            f"{folder}: a run record beside a metrics.jsonl of another run; keep one of "
            "them (a record is restored only where no run folder is)"
        )
    belongs = {"version": __version__, "config": record["config"]}
    check_belongs(belongs, to_dict(config), Path(folder) / RECORD_FILE, against, ignore=RESUMABLE)
    return record


def counters(run: str | Path) -> dict[str, Any]:
    """A run's counters: from its checkpoint, or from its record."""
    from needsrl.training.checkpoint import load_checkpoint

    if has_network(run):
        return load_checkpoint(run, kind="networks")["counters"]
    record = read_record(run)
    if record is None:
        raise InputError(f"{run}: no checkpoint.pt and no {RECORD_FILE}; allowed: a run folder")
    return record["counters"]


def compact_log(text: str, digits: int = 6) -> bytes:
    """A metrics log as a record keeps it: ``perf/*`` dropped, floats to ``digits``
    significant digits (a metric's later digits are noise of its own estimate)."""

    def short(value: Any) -> Any:
        return float(f"{value:.{digits}g}") if isinstance(value, float) else value

    lines = []
    for line in text.splitlines():
        if line.strip():
            rec = json.loads(line)
            lines.append(
                json.dumps({k: short(v) for k, v in rec.items() if not k.startswith("perf/")})
            )
    return ("\n".join(lines) + "\n").encode()


def _write_record(dest: Path, files: dict[str, bytes]) -> None:
    """Replace whatever record is in ``dest`` by ``files``: the old record file goes
    first and the new one comes last, so a record that counts is always whole."""
    dest.mkdir(parents=True, exist_ok=True)
    (dest / RECORD_FILE).unlink(missing_ok=True)
    for name in CACHES:
        if name not in files:
            (dest / name).unlink(missing_ok=True)  # a stale cache of another run
    for name, data in files.items():
        if name != RECORD_FILE:
            write_atomic(dest / name, lambda f, data=data: f.write(data))
    write_atomic(dest / RECORD_FILE, lambda f: f.write(files[RECORD_FILE]))


def archive_run(run: str | Path, dest: str | Path) -> dict[str, Any]:
    """Write the record of the finished run ``run`` into ``dest`` (replacing one there);
    returns it. A run that has not finished, is in use, or is not a run, is refused."""
    from needsrl.experiments.sweep_backends import is_finished
    from needsrl.training.checkpoint import read_resume
    from needsrl.training.config import TrainConfig
    from needsrl.training.run_lock import in_use

    run, dest = Path(run), Path(dest)
    if not (run / "config.yaml").exists():
        raise InputError(f"{run}: no config.yaml; allowed: a run folder")
    if run.resolve() == dest.resolve():
        raise InputError(f"--out: {dest} is the run itself; allowed: another folder")
    cfg = load_yaml(TrainConfig, run / "config.yaml")
    if is_record(run):  # a record already: copied as it is
        record = check_record(run, cfg, f"{run}/config.yaml")
        names = ("config.yaml", METRICS_GZ, *CACHES, RECORD_FILE)
        _write_record(dest, {n: (run / n).read_bytes() for n in names if (run / n).exists()})
        return record
    if in_use(run):
        raise InputError(f"{run}: in use by a trainer; allowed: a run no process is training")
    saved = read_resume(run, cfg)["counters"]
    if not is_finished(cfg, saved):
        raise InputError(
            f"{run}: at {saved['env_steps']} of {cfg.total_env_steps} env-steps; "
            "allowed: a finished run (resume it first)"
        )
    record = {"format": RECORD_FORMAT, "config": to_dict(cfg), "counters": saved}
    # mtime=0: the same log gives the same bytes, so a record that did not change stays
    # unchanged in git
    log = gzip.compress(compact_log((run / "metrics.jsonl").read_text()), mtime=0)
    files = {"config.yaml": (run / "config.yaml").read_bytes(), METRICS_GZ: log}
    files |= {name: (run / name).read_bytes() for name in CACHES if (run / name).exists()}
    files[RECORD_FILE] = (json.dumps(record, indent=1) + "\n").encode()
    _write_record(dest, files)
    return record


def archive_sweep(sweep: str | Path, dest: str | Path) -> dict[str, list[str]]:
    """A record of every finished run of the sweep folder ``sweep`` in ``dest``, with the
    sweep's spec; returns ``{"archived": names, "uncached": names}``, the second the runs
    of a Fig. 4 sweep (its grid varies the needs mode) whose records lack a cache of
    ``FIG4_CACHES``; other sweeps have no such caches to lack (left out: runs not finished).
    With no finished run nothing is written: a folder holding only the spec would be a
    record of nothing."""
    from needsrl.experiments.fig4 import GRID_FIELD
    from needsrl.experiments.sweep import (
        SPEC_FILE,
        check_spec_file,
        load_spec,
        plan,
        run_status,
        save_spec,
    )

    sweep, dest = Path(sweep), Path(dest)
    if not (sweep / SPEC_FILE).exists():
        raise InputError(f"{sweep}: no {SPEC_FILE}; allowed: a sweep folder")
    if dest.resolve().is_relative_to(sweep.resolve()):
        raise InputError(f"--out: {dest} is inside the sweep {sweep}; allowed: another folder")
    spec = load_spec(sweep / SPEC_FILE)
    check_spec_file(dest, spec)  # records of one sweep only
    done = [r for r in plan(spec, sweep / SPEC_FILE) if run_status(sweep / r.name, r.config)[1]]
    if not done:
        return {"archived": [], "uncached": []}
    for r in done:
        archive_run(sweep / r.name, dest / r.name)
    save_spec(spec, dest)
    uncached = [
        r.name
        for r in done
        if GRID_FIELD in spec.grid and not all((dest / r.name / c).exists() for c in FIG4_CACHES)
    ]
    return {"archived": [r.name for r in done], "uncached": uncached}


def restore_records(records: str | Path, sweep: str | Path) -> dict[str, list[str]]:
    """Copy the records in ``records`` into the sweep folder ``sweep`` (made if missing),
    each only where that run has no folder yet; returns ``{"restored": names, "kept":
    names}``, the second the runs left as they were. The records' spec is checked against
    the sweep's as a sweep checks its own, but the sweep's may list more seeds after the
    records' (seeds added since they were archived: their runs are the folder's own)."""
    from needsrl.experiments.sweep import (
        SPEC_FILE,
        check_spec_file,
        has_more_seeds,
        load_spec,
        plan,
        save_spec,
    )

    records, sweep = Path(records), Path(sweep)
    if not (records / SPEC_FILE).exists():
        raise InputError(f"{records}: no {SPEC_FILE}; allowed: a folder `needsrl archive` wrote")
    spec = load_spec(records / SPEC_FILE)
    if has_more_seeds(sweep / SPEC_FILE, spec):  # the rest must agree all the same
        seeds = load_spec(sweep / SPEC_FILE).seeds
        check_spec_file(sweep, dataclasses.replace(spec, seeds=seeds))
    else:
        check_spec_file(sweep, spec)
    sweep.mkdir(parents=True, exist_ok=True)
    restored, kept = [], []
    for r in plan(spec, records / SPEC_FILE):
        if read_record(records / r.name) is None:
            continue  # not archived: the sweep trains it
        if (sweep / r.name).exists():
            kept.append(r.name)
            continue
        check_record(records / r.name, r.config, f"{records / SPEC_FILE}")
        tmp = sweep / f".{r.name}.restoring"
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(records / r.name, tmp)
        tmp.rename(sweep / r.name)  # whole, or not at all
        restored.append(r.name)
    save_spec(spec, sweep)
    return {"restored": restored, "kept": kept}
