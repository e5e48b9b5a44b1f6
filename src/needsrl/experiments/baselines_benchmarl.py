"""BenchMARL's runs of ``needsrl reproduce baselines``: when one is finished, and how one is
trained (from scratch: BenchMARL does not resume), locked so that two comparisons of one
folder (two lanes, each ``--only`` some runs) never train or empty the same run."""

from __future__ import annotations

import contextlib
import shutil
import signal
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from needsrl.configs import InputError
from needsrl.experiments.baselines_records import BENCHMARL_RECORD, saved_benchmarl
from needsrl.experiments.baselines_scores import POLICY_FILE
from needsrl.training.run_lock import LOCK_FILE, RunInUse, RunLock

LOG_FILE = "benchmarl.log"
"""A BenchMARL run's own console output (its progress bar, TorchRL's messages), kept in its folder."""


def benchmarl_finished(folder: Path, settings: dict) -> bool:
    """Whether a BenchMARL run folder holds this run's saved policies (or its record). Saved
    policies of other settings are refused by name; of a lower budget, they are trained
    again from scratch (BenchMARL does not resume; a record, which holds no policies, the
    same); of a higher one, refused (see :func:`check_budget`)."""
    run = saved_benchmarl(folder)  # its policies, or its record (baselines_records)
    if run is None:
        return False
    path = folder / (POLICY_FILE if "groups" in run else BENCHMARL_RECORD)
    saved = run["settings"]
    differ = sorted(k for k in set(saved) | set(settings) if saved.get(k) != settings.get(k))
    if [k for k in differ if k != "env_steps"]:
        changes = "; ".join(f"{k}: {saved.get(k)!r} -> {settings.get(k)!r}" for k in differ)
        raise InputError(
            f"{path}: trained with other settings ({changes}); use a new --out for another "
            "comparison"
        )
    check_budget(path, saved["env_steps"], settings["env_steps"])
    return not differ


def check_budget(path: Path, trained: int, requested: int) -> None:
    """Refuse a budget below the one ``path`` was trained to: needsrl's finished runs would
    count as done past it while BenchMARL's trained again, and the comparison would set
    unequal budgets side by side."""
    if requested < trained:
        raise InputError(
            f"--env-steps: got {requested:,}; {path} was trained to {trained:,}, and a "
            "comparison may only raise its budget: use a new --out for a lower one"
        )


@contextlib.contextmanager
def _torchrl_log_to(stream: Any) -> Iterator[None]:
    """TorchRL's logger writes to ``stream`` meanwhile: its handler holds the ``sys.stdout``
    of TorchRL's import, which ``redirect_stdout`` does not reach."""
    import logging

    handlers = [h for h in logging.getLogger("torchrl").handlers if hasattr(h, "setStream")]
    previous = [h.stream for h in handlers]
    for h in handlers:
        h.setStream(stream)
    try:
        yield
    finally:
        for h, old in zip(handlers, previous, strict=True):
            h.setStream(old)


def train_benchmarl(folder: str, settings: dict) -> dict[str, Any]:
    """Train one BenchMARL run from scratch in ``folder`` (emptied first) and save its
    policies there; a pool job. BenchMARL's own output (its progress bar, TorchRL's
    messages) goes to ``folder/LOG_FILE``, not to the comparison's console.

    The folder is locked meanwhile (:class:`RunLock`), as needsrl's runs are. A run that
    another process trains, or finished since the comparison planned its jobs, is left as
    it is: ``{"elsewhere": True}``, as a sweep's run held elsewhere."""
    from needsrl.interop.benchmarl_eval import save_policies
    from needsrl.interop.benchmarl_task import make_experiment

    path = Path(folder)
    try:
        lock = RunLock(path)  # makes the folder
    except RunInUse:
        return {"elsewhere": True}
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C stops it
    try:
        if benchmarl_finished(path, settings):  # by another process, since the plan
            return {"elsewhere": True}
        for child in path.iterdir():  # an unfinished run: BenchMARL cannot resume it
            if child.name != LOCK_FILE:
                shutil.rmtree(child) if child.is_dir() else child.unlink()
        with (
            open(path / LOG_FILE, "w") as log,
            contextlib.redirect_stdout(log),
            contextlib.redirect_stderr(log),
            _torchrl_log_to(log),
        ):
            start = time.time()
            experiment = make_experiment(**settings, folder=path)
            experiment.run()
            seconds = time.time() - start
        meta = {"train_seconds": seconds, "run_id": uuid.uuid4().hex}
        save_policies(experiment, path / POLICY_FILE, settings, meta)
    finally:
        signal.signal(signal.SIGINT, previous)
        lock.release()
    return {"minutes": seconds / 60}
