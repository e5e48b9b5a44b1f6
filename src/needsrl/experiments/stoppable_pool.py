"""A spawn process pool that Ctrl-C stops as a whole: running jobs stop, queued ones never start.

Used by sweeps (``sweep_backends``) and the baselines comparison (``baselines``). Three
things a plain :class:`~concurrent.futures.ProcessPoolExecutor` gets wrong here:

- It hands a worker its next job before the parent hears that a job stopped, and such a
  job cannot be cancelled: without the pool's stop event, a sweep stopped by SIGINT to
  its process group went on with the runs queued next.
- A SIGINT sent to the parent alone never reaches the workers: a job that checks
  :func:`stop_requested` between its steps stops too (needsrl's training does; a job that
  does not, such as a BenchMARL run or an evaluation, runs to its end first).
- A second Ctrl-C that interrupted the pool's shutdown left it half shut (its manager
  thread died on a closed pipe, the idle workers waited for work forever, and the sweep
  hung at exit): once stopping, the parent ignores SIGINT until the pool is shut.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any

_STOP: Any = None
"""In a pool worker: the pool's stop event (set once the pool is stopping)."""


def stop_requested() -> bool:
    """Whether this process is a pool worker whose pool is stopping (False elsewhere)."""
    return _STOP is not None and _STOP.is_set()


def request_stop() -> None:
    """In a pool worker: stop the pool (no worker starts another job); elsewhere a no-op."""
    if _STOP is not None:
        _STOP.set()


def _init_worker(stop: Any) -> None:
    import torch

    global _STOP
    _STOP = stop
    torch.set_num_threads(1)  # jobs side by side, one core each
    # A terminal's Ctrl-C reaches every worker: an idle one ignores it; a running job
    # installs its own handler (Trainer.run) or none (then it runs to its end).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _job(fn: Callable[..., Any], args: tuple) -> Any:
    """``fn(*args)`` in a worker; None (not run) once the pool is stopping."""
    if stop_requested():
        return None
    try:
        return fn(*args)
    except KeyboardInterrupt:
        request_stop()  # this job stopped on Ctrl-C: no worker starts another
        raise


class StoppablePool:
    """``workers`` spawned processes (no fork of a process holding torch), one torch thread
    each. A job's future holds None if the pool stopped before the job started.

    Inside ``with``, in the main thread, SIGINT raises KeyboardInterrupt once; after that,
    or once :meth:`stop` began, SIGINT is ignored until the block ends (the workers see a
    terminal's Ctrl-C themselves). Leaving the block by an exception stops the pool.
    """

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.event = context.Event()
        self.executor = ProcessPoolExecutor(
            workers, mp_context=context, initializer=_init_worker, initargs=(self.event,)
        )
        self.futures: list[Future] = []
        self._stopping = False
        self._trapped = False
        self._previous: Any = None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` in a worker (``fn`` and its arguments must be picklable)."""
        future = self.executor.submit(_job, fn, args)
        self.futures.append(future)
        return future

    def as_completed(self) -> Iterator[Future]:
        """The submitted futures as they end."""
        return as_completed(self.futures)

    def stop(self) -> None:
        """Start no queued job, stop the running ones (those that check
        :func:`stop_requested`, after their current step), and wait for them."""
        self._stopping = True
        self.event.set()
        for future in self.futures:
            future.cancel()
        self.executor.shutdown(wait=True)

    def _interrupt(self, *_: Any) -> None:
        if not self._stopping:
            self._stopping = True
            raise KeyboardInterrupt

    def __enter__(self) -> StoppablePool:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._interrupt)
            self._trapped = True
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: Any) -> None:
        self._stopping = True  # no SIGINT breaks the shutdown, whichever way it goes
        try:
            if kind is None:
                self.executor.shutdown(wait=True)
            else:
                self.stop()
        finally:
            if self._trapped:
                signal.signal(signal.SIGINT, self._previous)
