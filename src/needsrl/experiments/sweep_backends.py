"""Where a sweep's runs train: a local process pool or Ray tasks, one run function for both.

Every backend calls :func:`run_cell`, which builds the same :class:`Trainer` as ``needsrl
train`` (``resume=True``: as ``needsrl train --resume``), so a run trained by a sweep is an
ordinary run folder and gives the same metrics on either backend.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from needsrl.configs import InputError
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


def run_cell(
    folder: str, config: TrainConfig, resume: bool, stop_when: Callable[[], bool] | None = None
) -> dict[str, Any]:
    """Train one run to its budget (a new one, or its checkpoint resumed); its counters.
    ``stop_when`` stops it between updates, as a first Ctrl-C does."""
    from needsrl.training.trainer import Trainer  # here: a spawned worker imports torch once

    trainer = Trainer(config, folder, resume=resume)
    try:
        trainer.run(progress=False, stop_when=stop_when)
    finally:
        trainer.close()
    counters = {"update": trainer.update, "env_steps": trainer.env_steps}
    counters["elapsed"] = trainer.elapsed
    return {**counters, "finished": is_finished(config, counters)}


def run_jobs(jobs: list[Job], backend: str, workers: int, report: Report) -> None:
    """Train ``jobs`` on ``backend`` with ``workers`` runs side by side; ``report`` each."""
    if not jobs:
        return
    if backend == "ray":
        run_ray(jobs, workers, report)
    else:
        run_local(jobs, workers, report)


_STOP: Any = None
"""In a pool worker: the pool's stop event (set once any run stopped on SIGINT)."""


def _init_worker(stop: Any) -> None:
    # A terminal's Ctrl-C reaches every worker: an idle one ignores it, a training one is
    # inside Trainer.run, whose own handler finishes the update and saves.
    global _STOP
    _STOP = stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_cell(folder: str, config: TrainConfig, resume: bool) -> dict[str, Any] | None:
    """:func:`run_cell` in a pool worker; None (not started) once the pool is stopping.

    A process pool hands a worker its next job before the parent hears that a run
    stopped, and such a job cannot be cancelled: without the event, a sweep stopped by
    SIGINT to its process group went on with the runs queued next.
    """
    if _STOP.is_set():
        return None
    try:  # the event also stops a running run: the parent may be the only one signalled
        result = run_cell(folder, config, resume, stop_when=_STOP.is_set)
    except KeyboardInterrupt:  # a second SIGINT, inside an update
        _STOP.set()
        raise
    if not result["finished"]:
        _STOP.set()  # this run stopped on SIGINT: no worker starts another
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
            if not result["finished"]:  # Trainer.run stopped on Ctrl-C: so does the sweep
                raise KeyboardInterrupt
        return
    context = multiprocessing.get_context("spawn")  # no fork of a process holding torch
    reported: set[str] = set()

    def collect(future: Future, job: Job) -> bool:
        """Report the job's end; True if it stopped on SIGINT or was never started."""
        reported.add(job.name)
        err = future.exception()
        result = None if err else future.result()
        if isinstance(err, KeyboardInterrupt) or (err is None and result is None):
            return True  # neither finished nor failed: it resumes on the next call
        report(job, result, err)
        return err is None and not result["finished"]

    stop = context.Event()
    pool = ProcessPoolExecutor(
        workers, mp_context=context, initializer=_init_worker, initargs=(stop,)
    )
    with _one_keyboard_interrupt() as stopping, pool:
        futures = {pool.submit(_pool_cell, str(j.folder), j.config, j.resume): j for j in jobs}
        try:
            for future in as_completed(futures):
                if collect(future, futures[future]):
                    # A worker's run stopped on SIGINT (a terminal's Ctrl-C, or a signal
                    # sent to the workers): the sweep stops too, as with one worker.
                    raise KeyboardInterrupt
        except KeyboardInterrupt:
            stopping()  # from here on, SIGINT cannot break the shutdown
            stop.set()  # a job already handed to a worker returns without training
            for future in futures:
                future.cancel()  # queued runs never start
            pool.shutdown(wait=True)  # running ones stop and save after their update
            for future, job in futures.items():
                if future.done() and not future.cancelled() and job.name not in reported:
                    collect(future, job)
            raise


@contextmanager
def _one_keyboard_interrupt() -> Iterator[Callable[[], None]]:
    """SIGINT raises KeyboardInterrupt here until the yielded function is called or it has
    raised once; later ones are ignored (a no-op off the main thread, which cannot trap it).

    A second Ctrl-C that interrupted the pool's shutdown left it half shut (its manager
    thread died on a closed pipe, the idle workers waited for work forever, and the sweep
    hung at exit). The workers see that Ctrl-C themselves, or the stop event, and stop.
    """
    stopping = False

    def stop() -> None:
        nonlocal stopping
        stopping = True

    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def interrupt(*_: Any) -> None:
        if not stopping:
            stop()
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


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
