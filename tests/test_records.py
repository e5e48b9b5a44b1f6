"""Run records: a finished sweep archived without checkpoints and copied back counts as
finished, draws the same Fig. 4, and refuses what it cannot do without its networks."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import QUICK_FIG4

from needsrl.cli.main import main
from needsrl.configs import InputError
from needsrl.experiments import fig4
from needsrl.experiments.records import RECORD_FILE, archive_run, archive_sweep, read_record
from needsrl.experiments.sweep import run_status
from needsrl.training.config import TrainConfig


def test_records_copied_back_are_finished_runs_that_draw_the_same_fig4(
    quick_fig4, tmp_path, monkeypatch
):
    records = tmp_path / "records"
    assert main(["archive", str(quick_fig4 / "runs"), "--out", str(records)]) == 0
    names = sorted(p.name for p in records.iterdir() if p.is_dir())
    assert len(names) == 8 and (records / "sweep.yaml").exists()
    run = records / "needs_mode=all-s0"
    assert not list(run.glob("*.pt")) and not (run / "tb").exists()
    assert read_record(run)["counters"]["env_steps"] >= fig4.QUICK_ENV_STEPS
    # A new machine: only the records.
    again = tmp_path / "again"
    shutil.copytree(records, again / "runs")
    monkeypatch.setattr(fig4, "evaluate_run", lambda *a, **k: pytest.fail("evaluated again"))
    monkeypatch.setattr(fig4, "last_frame", lambda *a, **k: pytest.fail("played again"))
    assert main(["reproduce", "fig4", "--out", str(again), *QUICK_FIG4]) == 0
    assert not list((again / "runs").rglob("checkpoint.pt"))  # nothing trained
    first = json.loads((quick_fig4 / "fig4.json").read_text())
    second = json.loads((again / "fig4.json").read_text())
    assert second["evaluations"] == first["evaluations"]  # the cache, as it was
    for mine, theirs in zip(second["claims"], first["claims"], strict=True):  # from the
        assert mine["verdict"] == theirs["verdict"]  # log at 6 digits: equal to about 1e-6
        for key in ("value", "low", "high"):
            assert mine[key] == pytest.approx(theirs[key], rel=1e-4, abs=1e-4), mine["claim"]
    assert second["flattening"] == pytest.approx(first["flattening"], rel=1e-4, abs=1e-4)
    # Archiving records again keeps them as they are (no network is needed for that).
    assert sorted(archive_sweep(again / "runs", tmp_path / "re")) == names
    for name in ("metrics.jsonl.gz", RECORD_FILE, "fig4_eval.json"):
        assert (tmp_path / "re" / names[0] / name).read_bytes() == (
            records / names[0] / name
        ).read_bytes()


def test_a_record_refuses_what_needs_its_network_and_a_config_it_was_not(quick_fig4, tmp_path):
    records = tmp_path / "records"
    archive_sweep(quick_fig4 / "runs", records)
    run = records / "needs_mode=all-s0"
    with pytest.raises(InputError, match="a run record .*fig4_eval.json"):
        fig4.evaluations(run, episodes=3)  # another episode count: it must play again
    (run / "fig4b_frame.npz").unlink()
    with pytest.raises(InputError, match="a run record .*fig4b_frame.npz"):
        fig4.paths_frame(run)
    other = TrainConfig(total_env_steps=fig4.QUICK_ENV_STEPS)
    with pytest.raises(InputError, match=f"{RECORD_FILE}: its config differs"):
        run_status(run, other)
    (run / RECORD_FILE).write_text("{}")
    with pytest.raises(InputError, match="not a run record"):
        read_record(run)


def test_only_a_finished_run_is_archived_and_no_train_draws_what_has_finished(
    quick_fig4, tmp_path, capsys
):
    part = tmp_path / "part"
    for name in ("needs_mode=all-s0", "needs_mode=own-s0", "needs_mode=others-s0"):
        shutil.copytree(quick_fig4 / "runs" / name, part / "runs" / name)
    shutil.copy(quick_fig4 / "runs" / "sweep.yaml", part / "runs")
    args = ["reproduce", "fig4", "--out", str(part), "--no-train", *QUICK_FIG4]
    for name in ("fig4_eval.json", "fig4b_frame.npz"):
        (part / "runs" / "needs_mode=own-s0" / name).unlink()
    assert main(args) == 2  # None-Needs has no finished run
    assert "no finished run of none" in capsys.readouterr().err
    for name in ("fig4_eval.json", "fig4b_frame.npz"):  # but the others are evaluated
        assert (part / "runs" / "needs_mode=own-s0" / name).exists()
    shutil.copytree(
        quick_fig4 / "runs" / "needs_mode=none-s1", part / "runs" / "needs_mode=none-s1"
    )
    assert main(args) == 0
    result = json.loads((part / "fig4.json").read_text())
    assert result["runs"]["none"] == ["needs_mode=none-s1"]
    assert {c["verdict"] for c in result["claims"]} == {"inconclusive"}  # one seed a variant
    assert not (part / "runs" / "needs_mode=all-s1").exists()  # nothing trained
    # An unfinished run is not archived.
    cfg = TrainConfig(total_env_steps=10 * fig4.QUICK_ENV_STEPS)
    run = part / "runs" / "needs_mode=all-s0"
    (run / "config.yaml").write_text(
        (run / "config.yaml")
        .read_text()
        .replace(
            f"total_env_steps: {fig4.QUICK_ENV_STEPS}", f"total_env_steps: {cfg.total_env_steps}"
        )
    )
    with pytest.raises(InputError, match="allowed: a finished run"):
        archive_run(run, tmp_path / "rec")
