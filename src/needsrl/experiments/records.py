"""Run records: a finished run without its checkpoints, small enough to keep in git.

Some machines do not keep run folders (a CI runner, a spot instance, or this project's own
sessions, whose files end with them), and a sweep of 2M-env-step runs can outlast one
machine. A *record* is what a finished run needs to count in a sweep's figures without its
networks:

- ``config.yaml`` as trained, and ``record.json``: the version, the config and the final
  counters (what makes ``needsrl sweep`` count the run finished);
- ``metrics.jsonl.gz``: the metrics log, gzipped, every value to 6 significant digits and
  without the machine's timings (``perf/*``): a third of the exact log's gzipped size, and
  nothing a figure reads changes beyond its 6th digit;
- the experiments' per-run caches that exist (``CACHES``: Fig. 4's evaluations and its 4b
  frame).

``needsrl archive SWEEP --out DIR`` writes one per finished run of a sweep folder, beside
the sweep's spec. Copied back into a sweep folder (``cp -rn DIR/. SWEEP``), records are
finished runs again: ``needsrl sweep`` trains only what they lack, and ``reproduce fig4``
draws them from their caches. Whatever needs a network (another opponent, Fig. 3,
crossplay, render, a resume) needs the run folder itself, and says so.
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path
from typing import Any

from needsrl.configs import InputError, load_yaml, to_dict, write_atomic, write_text_atomic

RECORD_FILE = "record.json"
METRICS_GZ = "metrics.jsonl.gz"
CACHES = ("fig4_eval.json", "fig4b_frame.npz")
"""The per-run caches of the experiments that a record keeps."""


def read_record(folder: str | Path) -> dict[str, Any] | None:
    """The record of a run folder (None if it has none); a torn file is refused by name."""
    path = Path(folder) / RECORD_FILE
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        record["counters"]["env_steps"]  # noqa: B018 (what the sweep reads)
        return record
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: not a run record ({err}); archive the run again") from err


def check_record(folder: str | Path, config: Any) -> dict[str, Any]:
    """The record of ``folder``, refused unless this version wrote it for ``config`` (but
    for the fields a resume may change), as a checkpoint is on resume."""
    from needsrl.training.checkpoint import check_belongs
    from needsrl.training.config import RESUMABLE

    record = read_record(folder)
    if record is None:
        raise InputError(f"{folder}: no {RECORD_FILE}; allowed: a folder `needsrl archive` wrote")
    source = Path(folder) / RECORD_FILE
    check_belongs(record, to_dict(config), source, "the sweep's config", ignore=RESUMABLE)
    return record


def has_network(folder: str | Path) -> bool:
    """Whether the run folder holds its checkpoint (a record alone does not)."""
    return (Path(folder) / "checkpoint.pt").exists()


def archive_run(run: str | Path, dest: str | Path) -> dict[str, Any]:
    """Write the record of the finished run ``run`` into ``dest`` (replacing one there);
    returns it. A run that has not finished, or is not a run, is refused by name."""
    from needsrl import __version__
    from needsrl.experiments.sweep_backends import is_finished
    from needsrl.training.checkpoint import read_resume
    from needsrl.training.config import TrainConfig

    run, dest = Path(run), Path(dest)
    if not (run / "config.yaml").exists():
        raise InputError(f"{run}: no config.yaml; allowed: a run folder")
    if not has_network(run):
        record = check_record(run, load_yaml(TrainConfig, run / "config.yaml"))
        if run.resolve() != dest.resolve():  # a record already: copied as it is
            _copy_record(run, dest)
        return record
    cfg = load_yaml(TrainConfig, run / "config.yaml")
    counters = read_resume(run, cfg)["counters"]
    if not is_finished(cfg, counters):
        raise InputError(
            f"{run}: at {counters['env_steps']} of {cfg.total_env_steps} env-steps; "
            "allowed: a finished run (resume it first)"
        )
    record = {"version": __version__, "config": to_dict(cfg), "counters": counters}
    dest.mkdir(parents=True, exist_ok=True)
    write_text_atomic(dest / "config.yaml", (run / "config.yaml").read_text())
    metrics = compact_log((run / "metrics.jsonl").read_text())
    # mtime=0: the same log gives the same bytes, so a record that did not change stays
    # unchanged in git
    write_atomic(dest / METRICS_GZ, lambda f: f.write(gzip.compress(metrics, mtime=0)))
    for name in CACHES:
        if (run / name).exists():
            write_atomic(dest / name, lambda f, name=name: f.write((run / name).read_bytes()))
    write_text_atomic(dest / RECORD_FILE, json.dumps(record, indent=1) + "\n")  # last: the
    return record  # record counts only once the rest is there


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


def _copy_record(src: Path, dest: Path) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", METRICS_GZ, *CACHES, RECORD_FILE):
        if (src / name).exists():
            shutil.copyfile(src / name, dest / name)


def archive_sweep(sweep: str | Path, dest: str | Path) -> list[str]:
    """A record of every finished run of the sweep folder ``sweep`` in ``dest``, with the
    sweep's spec; returns the names archived (runs not finished are left out)."""
    from needsrl.experiments.sweep import SPEC_FILE, load_spec, plan, run_status

    sweep, dest = Path(sweep), Path(dest)
    if not (sweep / SPEC_FILE).exists():
        raise InputError(f"{sweep}: no {SPEC_FILE}; allowed: a sweep folder")
    spec = load_spec(sweep / SPEC_FILE)
    done = [r for r in plan(spec, sweep / SPEC_FILE) if run_status(sweep / r.name, r.config)[1]]
    for r in done:
        archive_run(sweep / r.name, dest / r.name)
    dest.mkdir(parents=True, exist_ok=True)
    write_text_atomic(dest / SPEC_FILE, (sweep / SPEC_FILE).read_text())
    return [r.name for r in done]
