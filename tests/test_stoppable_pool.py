"""The process pool that sweeps and the baselines comparison share (no signals here: the
SIGINT cases are end to end in test_sweep.py and test_baselines.py)."""

import time
from pathlib import Path

from needsrl.experiments.stoppable_pool import StoppablePool, stop_requested


def _wait_for_stop(started: str, seconds: float) -> str:
    """A job that says it started (a file), then runs until its pool stops."""
    Path(started).touch()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if stop_requested():
            return "stopped"
        time.sleep(0.05)
    return "ran to its end"


def _until_started(*marks: Path) -> None:
    deadline = time.monotonic() + 120
    while not all(m.exists() for m in marks):
        assert time.monotonic() < deadline, "the workers never started their jobs"
        time.sleep(0.1)


def test_stop_reaches_the_running_jobs_and_no_queued_job_runs(tmp_path):
    assert not stop_requested()  # outside a pool worker: never
    marks = [tmp_path / f"job{i}" for i in range(3)]
    with StoppablePool(2) as pool:
        jobs = [pool.submit(_wait_for_stop, str(m), 120.0) for m in marks]
        _until_started(*marks[:2])
        start = time.monotonic()
        pool.stop()
        assert time.monotonic() - start < 60  # the jobs stopped, not ran their 120 s
    assert [f.result() for f in jobs[:2]] == ["stopped", "stopped"]
    assert jobs[2].cancelled() or jobs[2].result() is None  # the queued job never ran
    assert not marks[2].exists()


def test_an_error_leaving_the_block_stops_the_pool(tmp_path):
    pool = StoppablePool(1)
    try:
        with pool:
            job = pool.submit(_wait_for_stop, str(tmp_path / "job"), 120.0)
            _until_started(tmp_path / "job")
            raise ValueError("a report failed")
    except ValueError:
        pass
    assert job.result(timeout=60) == "stopped"
