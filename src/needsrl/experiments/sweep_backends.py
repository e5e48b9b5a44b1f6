"""Where a sweep's runs train: a local process pool or Ray tasks, one run function for both.

Every backend calls :func:`run_cell`, which builds the same :class:`Trainer` as ``needsrl
train`` (``resume=True``: as ``needsrl train --resume``), so a run trained by a sweep is an
ordinary run folder and gives the same metrics on either backend.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from needsrl.configs import InputError
from needsrl.experiments.stoppable_pool import StoppablePool, request_stop, stop_requested
from needsrl.training.config import TrainConfig

BACKENDS = ("local", "ray")
"""The sweep's backends (``needsrl sweep --backend``)."""
RAY_HINT = 'pip install -e ".[ray]"'
"""How to install the ray backend's extra."""


@dataclass(frozen=True)
class Job:
    """A run to train."""

    name: str
    """The run's folder name in the sweep (``<cell>-s<seed>``)."""
    folder: Path
    """The run folder."""
    config: TrainConfig
    """The run's config (the cell's overrides, its seed, one torch thread)."""
    resume: bool
    """Continue the checkpoint in ``folder`` (else a new run)."""


Report = Callable[[Job, "dict[str, Any] | None", "BaseException | None"], None]
"""Called once per job as it ends: its :func:`run_cell` result, or the exception it raised."""


def is_finished(config: TrainConfig, counters: dict[str, Any]) -> bool:
    """Whether a run with these checkpoint counters has nothing left to train."""
    if counters["env_steps"] >= config.total_env_steps:
        return True
    return config.max_minutes is not None and counters["elapsed"] >= 60 * config.max_minutes


def run_cell(folder: str, config: TrainConfig, resume: bool) -> dict[str, Any]:
    """Train one run to its budget (a new one, or its checkpoint resumed); its counters.
    A run that another process took since the sweep planned it is left to that process:
    ``{"elsewhere": True, "finished": False, ...}``."""
    from needsrl.training.run_lock import RunInUse
    from needsrl.training.trainer import Trainer  # here: a spawned worker imports torch once

    try:
        trainer = Trainer(config, folder, resume=resume)
    except RunInUse:
        return {
            "update": None,
            "env_steps": None,
            "elapsed": None,
            "finished": False,
            "elsewhere": True,
        }
    with trainer:  # in a pool worker, the pool's stop event stops it too (SIGINT: parent)
        trainer.run(progress=False, stop_when=stop_requested)
    counters = {"update": trainer.update, "env_steps": trainer.env_steps}
    counters["elapsed"] = trainer.elapsed
    return {**counters, "finished": is_finished(config, counters)}


def stopped_short(result: dict[str, Any]) -> bool:
    """Whether a run returned unfinished because it was stopped (Ctrl-C), not because
    another process has it."""
    return not result["finished"] and not result.get("elsewhere", False)


def run_jobs(jobs: list[Job], backend: str, workers: int, report: Report) -> None:
    """Train ``jobs`` on ``backend`` with ``workers`` runs side by side; ``report`` each."""
    if not jobs:
        return
    if backend == "ray":
        run_ray(jobs, workers, report)
    else:
        run_local(jobs, workers, report)


def _pool_cell(folder: str, config: TrainConfig, resume: bool) -> dict[str, Any]:
    """:func:`run_cell` in a pool worker: a run that stopped short stops the pool."""
    result = run_cell(folder, config, resume)
    if stopped_short(result):
        request_stop()  # this run stopped on SIGINT: no worker starts another
    return result


def run_local(jobs: list[Job], workers: int, report: Report) -> None:
    """A spawn process pool of ``workers``; with one worker, the runs train in this process
    one after another (the same function, without a worker's start-up)."""
    if workers == 1:
        for job in jobs:
            try:
                result = run_cell(str(job.folder), job.config, job.resume)
            except Exception as err:
                report(job, None, err)
                continue
            report(job, result, None)
            if stopped_short(result):  # Trainer.run stopped on Ctrl-C: so does the sweep
                raise KeyboardInterrupt
        return
    reported: set[str] = set()

    def collect(future: Future, job: Job) -> bool:
        """Report the job's end; True if it stopped on SIGINT or was never started."""
        reported.add(job.name)
        err = future.exception()
        result = None if err else future.result()
        if isinstance(err, KeyboardInterrupt) or (err is None and result is None):
            return True  # neither finished nor failed: it resumes on the next call
        report(job, result, err)
        return err is None and stopped_short(result)

    with StoppablePool(workers) as pool:
        futures = {pool.submit(_pool_cell, str(j.folder), j.config, j.resume): j for j in jobs}
        try:
            for future in pool.as_completed():
                if collect(future, futures[future]):
                    # A worker's run stopped on SIGINT (a terminal's Ctrl-C, or a signal
                    # sent to the workers): the sweep stops too, as with one worker.
                    raise KeyboardInterrupt
        except KeyboardInterrupt:
            pool.stop()  # queued runs never start; running ones save after their update
            for future, job in futures.items():
                if future.done() and not future.cancelled() and job.name not in reported:
                    collect(future, job)
            raise


def run_ray(jobs: list[Job], workers: int, report: Report) -> None:
    """Ray tasks of one CPU each: on the cluster at ``RAY_ADDRESS`` if set, else on a local
    Ray instance of ``workers`` CPUs (an instance already started is used as it is)."""
    try:
        import ray
    except ImportError as err:
        raise InputError(f"--backend ray: ray is not installed; {RAY_HINT}") from err
    started = not ray.is_initialized()
    if started:
        address = os.environ.get("RAY_ADDRESS")
        ray.init(address=address) if address else ray.init(num_cpus=workers)
    task = ray.remote(num_cpus=1)(run_cell)
    refs = {task.remote(str(j.folder), j.config, j.resume): j for j in jobs}
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                job = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as err:  # a RayTaskError: a bad input keeps its own one line
                    cause = getattr(err, "cause", None)
                    report(job, None, cause if isinstance(cause, InputError) else err)
                else:
                    report(job, result, None)
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref)  # a cancelled run keeps its last checkpoint (written atomically)
        raise
    finally:
        if started:
            ray.shutdown()
