"""One process per run folder: a second trainer or sweep never writes into a run in use."""

from __future__ import annotations

import os

import pytest
from test_ppo import small
from test_sweep import NAMES, SPEC

from needsrl.experiments.sweep import run_sweep
from needsrl.training import trainer as trainer_module
from needsrl.training.run_lock import RunInUse, RunLock, in_use
from needsrl.training.trainer import Trainer


def test_a_locked_folder_refuses_a_second_lock_until_released(tmp_path):
    folder = tmp_path / "run"
    first = RunLock(folder)
    assert in_use(folder)
    with pytest.raises(
        RunInUse, match=rf"{folder}: in use by another process \(pid {os.getpid()}\)"
    ):
        RunLock(folder)
    first.release()
    first.release()  # idempotent
    assert not in_use(folder)
    RunLock(folder).release()
    assert not in_use(tmp_path / "never-made")


def test_a_trainer_refuses_a_run_in_use_before_building_a_world(tmp_path, monkeypatch):
    held = RunLock(tmp_path)

    def no_world(*args, **kwargs):
        raise AssertionError("a world was built for a run in use")

    with monkeypatch.context() as m:
        m.setattr(trainer_module, "VectorTrackingEnv", no_world)
        with pytest.raises(RunInUse, match="in use by another process"):
            Trainer(small(), tmp_path)
    held.release()
    with Trainer(small(), tmp_path) as t:  # free again: it trains, holding the folder
        assert in_use(tmp_path)
        t.run(progress=False)
    assert not in_use(tmp_path) and (tmp_path / "checkpoint.pt").exists()


@pytest.mark.parametrize("fails", ["world", "build"])
def test_a_run_that_cannot_be_built_leaves_its_folder_and_threads_as_they_were(
    tmp_path, monkeypatch, fails
):
    import torch

    threads, closed = torch.get_num_threads(), []

    class World:
        def __init__(self, *args, **kwargs):
            if fails == "world":
                raise RuntimeError("world failed")

        def close(self):
            closed.append(True)

    def broken(self, saved, frozen):
        raise RuntimeError("build failed")

    monkeypatch.setattr(trainer_module, "VectorTrackingEnv", World)
    monkeypatch.setattr(Trainer, "_build", broken)
    torch.set_num_threads(3)  # not the trainer's 1, so a thread count left behind shows
    try:
        with pytest.raises(RuntimeError, match=f"{fails} failed"):
            Trainer(small(), tmp_path)
        assert torch.get_num_threads() == 3 and not in_use(tmp_path)
        assert closed == ([True] if fails == "build" else [])
    finally:
        torch.set_num_threads(threads)


def test_a_sweep_leaves_a_run_in_use_to_its_owner(tmp_path):
    out = tmp_path / "sweep"
    held = RunLock(out / NAMES[0])  # another sweep, say, is training this run
    rows = run_sweep(SPEC, out, workers=1, progress=False)
    held.release()
    assert not (out / NAMES[0] / "checkpoint.pt").exists()  # never touched
    assert (out / NAMES[1] / "checkpoint.pt").exists()
    assert {r["run"] for r in rows} >= set(NAMES)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_taken_after_the_sweep_planned_it_is_skipped_not_failed(
    tmp_path, monkeypatch, workers
):
    # Another sweep takes the first run between this sweep's plan and the run's start.
    from needsrl.experiments import sweep as sweep_module

    out = tmp_path / "sweep"
    monkeypatch.setattr(sweep_module, "in_use", lambda folder: False)  # the plan saw it free
    held = RunLock(out / NAMES[0])
    rows = run_sweep(SPEC, out, workers=workers, progress=False)  # no failure raised
    held.release()
    assert not (out / NAMES[0] / "checkpoint.pt").exists()
    assert (out / NAMES[1] / "checkpoint.pt").exists()
    assert [r["run"] for r in rows if r.get("error")] == []


def test_the_summary_reads_a_run_another_process_finished_from_its_log(tmp_path):
    import json

    from needsrl.experiments.sweep import SweepProgress, plan, summary_rows

    runs = plan(SPEC)
    out = tmp_path / "sweep"
    # This sweep planned both runs unstarted; another process then finished the first.
    (out / NAMES[0]).mkdir(parents=True)
    total = runs[0].config.total_env_steps
    (out / NAMES[0] / "metrics.jsonl").write_text(json.dumps({"global_step": total}) + "\n")
    view = SweepProgress(out, runs, {r.name: 0 for r in runs}, set(), workers=1)
    rows = {r["run"]: r for r in summary_rows(out, SPEC, runs, view, {})}
    assert rows[NAMES[0]]["finished"] and rows[NAMES[0]]["env_steps"] == total
    assert not rows[NAMES[1]]["finished"] and rows[NAMES[1]]["env_steps"] == 0
