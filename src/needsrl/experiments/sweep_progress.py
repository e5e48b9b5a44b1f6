"""A sweep's progress bar and its summary: what every run has logged, read from the runs'
own logs (another process may be training some of them)."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from needsrl.configs import InputError, write_text_atomic
from needsrl.training.logger import read_gz_log

if TYPE_CHECKING:
    from needsrl.experiments.sweep import SweepRun, SweepSpec


def _last_record(path: Path) -> dict[str, Any] | None:
    """The last complete record of a metrics.jsonl (None if none): read from its tail, as
    the file may be long and a run may be writing it."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(f.tell() - 65536, 0))
            tail = f.read()
    except FileNotFoundError:  # a record keeps its log gzipped, and whole
        try:
            tail = read_gz_log(path.with_name(path.name + ".gz")).encode()
        except (OSError, InputError):  # missing or torn: the summary lacks it
            return None
    except OSError:
        return None
    for line in reversed(tail.splitlines()):
        try:
            return json.loads(line)
        except ValueError:  # a line cut by the tail's start or still being written
            continue
    return None


class SweepProgress:
    """The sweep's tqdm bar: the env-steps of its runs (its rate: the sweep's env-steps/s),
    with runs done, running and left; a thread reads the run folders every second. Its
    runs are those this sweep trains and those finished: not the runs ``--only`` left out
    or another process holds."""

    def __init__(
        self, out: Path, runs: list[SweepRun], steps: dict[str, int], done: set[str], workers: int
    ) -> None:
        """``steps``: each run's env-steps from its checkpoint; ``done``: the finished runs."""
        self.out, self.runs, self.workers = out, runs, workers
        self.steps, self.done = dict(steps), set(done)
        self.failed: set[str] = set()
        self._lock, self._stop = threading.Lock(), threading.Event()
        self.bar: tqdm | None = None
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def start(self, enabled: bool, label: str) -> None:
        total = sum(r.config.total_env_steps for r in self.runs)
        now = sum(min(self.steps[r.name], r.config.total_env_steps) for r in self.runs)
        # initial: the rate counts only the env-steps this session trains
        self.bar = tqdm(
            total=total, initial=now, disable=not enabled, unit="step", unit_scale=True, desc=label
        )
        self.refresh()
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.wait(1.0):
            for run in self.runs:
                if run.name not in self.done:
                    record = _last_record(self.out / run.name / "metrics.jsonl")
                    if record is not None:
                        with self._lock:
                            self.steps[run.name] = int(record["global_step"])
            self.refresh()

    def end(self, name: str, env_steps: int | None, finished: bool) -> None:
        """A run ended: its env-steps (None: it failed) and whether it finished."""
        with self._lock:
            if env_steps is None:
                self.failed.add(name)
            else:
                self.steps[name] = env_steps
                if finished:
                    self.done.add(name)
        self.refresh()

    def refresh(self) -> None:
        with self._lock:
            if self.bar is None:
                return
            now = sum(min(self.steps[r.name], r.config.total_env_steps) for r in self.runs)
            waiting = len(self.runs) - len(self.done) - len(self.failed)
            running = min(self.workers, waiting)
            self.bar.update(now - self.bar.n)
            failed = f", {len(self.failed)} failed" if self.failed else ""
            self.bar.set_postfix_str(
                f"runs {len(self.done)} done, {running} running, {waiting - running} left{failed}"
            )

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self.refresh()
        if self.bar is not None:
            self.bar.close()


def summary_rows(
    out: Path, spec: SweepSpec, runs: list[SweepRun], progress: SweepProgress, errors: dict
) -> list[dict[str, Any]]:
    """One row per run: cell, seed, grid values, env-steps and its last metrics record.
    A run's env-steps and whether it finished also come from its own log, which is newer
    than this sweep's view when another process trains it."""
    rows = []
    for run in runs:
        record = _last_record(out / run.name / "metrics.jsonl")
        logged = int(record.get("global_step", 0)) if record else 0
        row = {
            "sweep": spec.name,
            "run": run.name,
            "cell": run.cell,
            "seed": run.seed,
            "values": run.values,
            "env_steps": max(progress.steps[run.name], logged),
            "total_env_steps": run.config.total_env_steps,
            "finished": run.name in progress.done or logged >= run.config.total_env_steps,
            "metrics": record,
        }
        if run.name in errors:
            row["error"] = f"{type(errors[run.name]).__name__}: {errors[run.name]}"
        rows.append(row)
    return rows


def write_summary(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write ``rows`` as JSON lines, atomically (a reader never sees half a file)."""
    write_text_atomic(path, "".join(json.dumps(row) + "\n" for row in rows))
