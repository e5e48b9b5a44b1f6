"""Records of a baselines comparison: its finished runs without their networks, small
enough for git, so that ``needsrl reproduce baselines`` can span machines or sessions.

A comparison folder (``OUT`` of ``reproduce baselines``) holds needsrl's runs as a sweep
(``OUT/needsrl``) and BenchMARL's runs one folder each (``OUT/benchmarl/<method>-s<seed>``).
Its record, ``needsrl archive OUT --out DIR``, keeps

- ``DIR/needsrl``: the sweep's run records (:mod:`needsrl.experiments.records`: the config,
  the final counters, the metrics log and the run's cached evaluations, ``EVAL_FILE``);
- ``DIR/benchmarl/<run>``: ``BENCHMARL_RECORD`` (the run's settings, its env-steps and its
  meta, as its ``policies.pt`` holds them, without the policies), ``CURVE_FILE`` (the
  learning curve ``curves.png`` draws, read from BenchMARL's CSV logs) and the cached
  evaluations.

``needsrl restore DIR --into OUT`` copies them back where a run has no folder yet; there
they are finished runs, which ``reproduce baselines`` neither trains nor evaluates again
(its evaluations come from the cache). A record cannot be evaluated again (another episode
count) or trained further (a larger budget: needsrl's record is refused, BenchMARL's run
trains again from scratch, as it would with its policies). Only finished runs with cached
evaluations are recorded (``reproduce baselines`` evaluates a run once it is trained;
``--no-train`` evaluates those that are not yet): a record without them could never be
scored. BenchMARL cannot resume, so an unfinished run is lost with its machine either way.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from needsrl.configs import InputError, write_text_atomic
from needsrl.experiments.baselines_scores import EVAL_FILE, POLICY_FILE
from needsrl.training.run_lock import in_use

BENCHMARL_RECORD = "benchmarl_record.json"
CURVE_FILE = "curve.json"
FORMAT = "needsrl-benchmarl-record-1"
NEEDSRL, BENCHMARL = "needsrl", "benchmarl"
"""The comparison folder's two parts (``baselines.run_baselines`` lays them out)."""


def is_comparison(folder: str | Path) -> bool:
    """Whether ``folder`` is a baselines comparison (or its record), not a sweep."""
    from needsrl.experiments.sweep import SPEC_FILE

    folder = Path(folder)
    return (folder / NEEDSRL / SPEC_FILE).exists() or (folder / BENCHMARL).is_dir()


def read_benchmarl_record(folder: str | Path) -> dict[str, Any] | None:
    """The record of a BenchMARL run folder (None if it has none), refused by name when torn
    or foreign, or without its learning curve."""
    folder = Path(folder)
    path = folder / BENCHMARL_RECORD
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if record.get("format") != FORMAT:
            raise ValueError(f"format {record.get('format')!r}, this needsrl reads {FORMAT!r}")
        for field in ("settings", "meta"):
            if not isinstance(record[field], dict):
                raise TypeError(f"its {field} is not a mapping")
        int(record["total_frames"])
        int(record["settings"]["env_steps"])
        float(record["meta"]["train_seconds"])
        str(record["meta"]["run_id"])
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise InputError(f"{path}: not a BenchMARL run record ({err}); archive it again") from err
    if not (folder / CURVE_FILE).exists():
        raise InputError(f"{folder}: a BenchMARL run record without its {CURVE_FILE}")
    return record


def saved_benchmarl(folder: str | Path) -> dict[str, Any] | None:
    """What a finished BenchMARL run saved (``settings``, ``total_frames``, ``meta``; and
    ``groups``, the policies, unless it is a record); None for a run that has not finished."""
    from needsrl.interop.benchmarl_eval import read_policies

    folder = Path(folder)
    if (folder / POLICY_FILE).is_file():
        return read_policies(folder / POLICY_FILE)
    return read_benchmarl_record(folder)


def benchmarl_curve(folder: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """A BenchMARL run's team return per episode against env-steps: from its CSV logs, or
    from its record."""
    from needsrl.interop.benchmarl_task import read_curve

    folder = Path(folder)
    if (folder / POLICY_FILE).is_file() or read_benchmarl_record(folder) is None:
        steps, values = read_curve(folder)
        return steps.astype(np.float64), values
    try:
        curve = json.loads((folder / CURVE_FILE).read_text())
        steps = np.asarray(curve["env_steps"], np.float64)
        values = np.asarray(curve["values"], np.float64)
        if steps.ndim != 1 or steps.shape != values.shape:
            raise ValueError(f"env_steps {steps.shape} and values {values.shape}")
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise InputError(f"{folder / CURVE_FILE}: not a learning curve ({err})") from err
    return steps, values


def _archive_benchmarl(run: Path, dest: Path) -> None:
    saved = saved_benchmarl(run)
    assert saved is not None  # the caller archives finished runs only
    record = {k: saved[k] for k in ("settings", "total_frames", "meta")}
    steps, values = benchmarl_curve(run)
    curve = {"env_steps": steps.tolist(), "values": values.tolist()}
    dest.mkdir(parents=True, exist_ok=True)
    (dest / BENCHMARL_RECORD).unlink(missing_ok=True)  # the record file last: whole or absent
    write_text_atomic(dest / CURVE_FILE, json.dumps(curve) + "\n")
    if (run / EVAL_FILE).exists():
        write_text_atomic(dest / EVAL_FILE, (run / EVAL_FILE).read_text())
    else:
        (dest / EVAL_FILE).unlink(missing_ok=True)  # a stale cache of another run
    write_text_atomic(dest / BENCHMARL_RECORD, json.dumps({"format": FORMAT, **record}) + "\n")


def _run_folders(folder: Path) -> list[Path]:
    """The run folders in ``folder`` (none if missing), not a half-copied ``.NAME.restoring``."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))


def archive_comparison(out: str | Path, dest: str | Path) -> dict[str, list[str]]:
    """A record of every finished and evaluated run of the comparison folder ``out`` in
    ``dest``; returns ``{"archived": names, "uncached": names}``, the second the finished
    runs left out because they have no cached evaluations yet (a record could never be
    scored: ``reproduce baselines --no-train`` evaluates them). With nothing archived
    nothing is written, as for a sweep (:func:`~needsrl.experiments.records.archive_sweep`)."""
    from needsrl.experiments.records import archive_run
    from needsrl.experiments.sweep import (
        SPEC_FILE,
        check_spec_file,
        load_spec,
        plan,
        run_status,
        save_spec,
    )

    out, dest = Path(out), Path(dest)
    if not is_comparison(out):
        raise InputError(f"{out}: not a baselines comparison (no {NEEDSRL}/{SPEC_FILE})")
    if dest.resolve().is_relative_to(out.resolve()):
        raise InputError(f"--out: {dest} is inside the comparison {out}; allowed: another folder")
    finished: list[tuple[str, Path]] = []
    spec = None
    if (out / NEEDSRL / SPEC_FILE).exists():
        spec = load_spec(out / NEEDSRL / SPEC_FILE)
        check_spec_file(dest / NEEDSRL, spec)  # records of one comparison only
        for r in plan(spec, out / NEEDSRL / SPEC_FILE):
            if run_status(out / NEEDSRL / r.name, r.config)[1]:
                finished.append((f"{NEEDSRL}/{r.name}", out / NEEDSRL / r.name))
    finished += [
        (f"{BENCHMARL}/{run.name}", run)
        for run in _run_folders(out / BENCHMARL)
        if saved_benchmarl(run) is not None
    ]
    uncached = [name for name, run in finished if not (run / EVAL_FILE).exists()]
    archived = [name for name, _ in finished if name not in uncached]
    if archived and spec is not None:  # first: the spec marks the folder as a comparison's
        save_spec(spec, dest / NEEDSRL)  # record, even if the copies below are cut short
    for name, run in finished:
        if name in archived:
            (archive_run if name.startswith(NEEDSRL) else _archive_benchmarl)(run, dest / name)
    return {"archived": archived, "uncached": uncached}


def restore_comparison(records: str | Path, out: str | Path) -> dict[str, list[str]]:
    """Copy a comparison's records into the comparison folder ``out``, each only where that
    run has no folder yet (or, for a BenchMARL run, a folder of an unfinished run that no
    process trains: it cannot resume); returns ``{"restored": names, "kept": names}``."""
    from needsrl.experiments.records import restore_records

    records, out = Path(records), Path(out)
    if not is_comparison(records):
        raise InputError(
            f"{records}: no {NEEDSRL}/ sweep and no {BENCHMARL}/ runs; allowed: a folder "
            "`needsrl archive` wrote of a baselines comparison"
        )
    restored, kept = [], []
    if (records / NEEDSRL).is_dir():
        done = restore_records(records / NEEDSRL, out / NEEDSRL)
        restored += [f"{NEEDSRL}/{n}" for n in done["restored"]]
        kept += [f"{NEEDSRL}/{n}" for n in done["kept"]]
    for run in _run_folders(records / BENCHMARL):
        if read_benchmarl_record(run) is None:
            continue
        name, target = f"{BENCHMARL}/{run.name}", out / BENCHMARL / run.name
        if target.exists() and (in_use(target) or saved_benchmarl(target) is not None):
            kept.append(name)
            continue
        shutil.rmtree(target, ignore_errors=True)  # an unfinished run, which cannot resume
        tmp = target.parent / f".{run.name}.restoring"
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(run, tmp)
        tmp.rename(target)  # whole, or not at all
        restored.append(name)
    return {"restored": restored, "kept": kept}
