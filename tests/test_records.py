"""Run records: a finished sweep archived without checkpoints and restored elsewhere counts
as finished, draws the same Fig. 4, and refuses what it cannot do without its networks."""

from __future__ import annotations

import dataclasses
import gzip
import json
import shutil

import pytest
from conftest import QUICK_FIG4

from needsrl.cli.main import main
from needsrl.configs import InputError, save_yaml
from needsrl.experiments import fig4
from needsrl.experiments.crossplay import sweep_runs
from needsrl.experiments.records import (
    METRICS_GZ,
    RECORD_FILE,
    archive_run,
    archive_sweep,
    read_record,
    restore_records,
)
from needsrl.experiments.sweep import SPEC_FILE, SUMMARY_FILE, SweepSpec, run_status, run_sweep
from needsrl.training.checkpoint import load_checkpoint
from needsrl.training.config import TrainConfig
from needsrl.training.trainer import Trainer

ALL_S0 = "needs_mode=all-s0"


@pytest.fixture(scope="module")
def records(quick_fig4, tmp_path_factory):
    """The records of the shared quick Fig. 4, written by the CLI."""
    out = tmp_path_factory.mktemp("records") / "fig4"
    assert main(["archive", str(quick_fig4 / "runs"), "--out", str(out)]) == 0
    return out


def _copy(records, tmp_path, name="copy"):
    """A private copy of the records (tests may break it)."""
    shutil.copytree(records, tmp_path / name)
    return tmp_path / name


def test_restored_records_are_finished_runs_that_draw_the_same_fig4(
    quick_fig4, records, tmp_path, monkeypatch
):
    names = sorted(p.name for p in records.iterdir() if p.is_dir())
    assert len(names) == 8 and (records / "sweep.yaml").exists()
    run = records / ALL_S0
    assert not list(run.glob("*.pt")) and not (run / "tb").exists()
    assert read_record(run)["counters"]["env_steps"] >= fig4.QUICK_ENV_STEPS
    # A new machine: only the records.
    again = tmp_path / "again"
    assert main(["restore", str(records), "--into", str(again / "runs")]) == 0
    monkeypatch.setattr(fig4, "evaluate_run", lambda *a, **k: pytest.fail("evaluated again"))
    monkeypatch.setattr(fig4, "last_frame", lambda *a, **k: pytest.fail("played again"))
    for extra in ([], ["--no-train"]):
        assert main(["reproduce", "fig4", "--out", str(again), *QUICK_FIG4, *extra]) == 0
        assert not list((again / "runs").rglob("checkpoint.pt"))  # nothing trained
        first = json.loads((quick_fig4 / "fig4.json").read_text())
        second = json.loads((again / "fig4.json").read_text())
        assert second["evaluations"] == first["evaluations"]  # the cache, as it was
        for mine, theirs in zip(second["claims"], first["claims"], strict=True):  # from the
            assert mine["verdict"] == theirs["verdict"]  # log at 6 digits: equal to ~1e-6
            for key in ("value", "low", "high"):
                assert mine[key] == pytest.approx(theirs[key], rel=1e-4, abs=1e-4), mine["claim"]
        assert second["flattening"] == pytest.approx(first["flattening"], rel=1e-4, abs=1e-4)
    rows = [json.loads(line) for line in (again / "runs" / SUMMARY_FILE).read_text().splitlines()]
    assert all(r["finished"] and r["metrics"]["global_step"] == r["env_steps"] for r in rows)
    # Archiving records again keeps them as they are (no network is needed for that).
    done = archive_sweep(again / "runs", tmp_path / "re")
    assert sorted(done["archived"]) == names and done["uncached"] == []
    for name in (METRICS_GZ, RECORD_FILE, "fig4_eval.json", "fig4b_frame.npz"):
        assert (tmp_path / "re" / ALL_S0 / name).read_bytes() == (run / name).read_bytes()


def test_a_sweep_of_other_fields_has_no_fig4_caches_to_lack(quick_fig4, tmp_path, capsys):
    """Only a Fig. 4 sweep's records are told that they lack Fig. 4's caches."""
    spec = json.loads(json.dumps(fig4.fig4_spec(fig4.QUICK_ENV_STEPS, 2, quick=True).base))
    spec["team_agent.needs_mode"] = "all"
    sweep = tmp_path / "other"
    shutil.copytree(quick_fig4 / "runs" / ALL_S0, sweep / "base-s0")
    for name in ("fig4_eval.json", "fig4b_frame.npz"):
        (sweep / "base-s0" / name).unlink()
    save_yaml(SweepSpec(name="other", base=spec, seeds=(0,)), sweep / SPEC_FILE)
    assert main(["archive", str(sweep), "--out", str(tmp_path / "rec")]) == 0
    out = capsys.readouterr().out
    assert "base-s0" in out and "no Fig. 4 caches" not in out
    assert archive_sweep(sweep, tmp_path / "rec2") == {"archived": ["base-s0"], "uncached": []}


def test_restore_leaves_existing_run_folders_and_a_larger_budget_is_refused(
    quick_fig4, records, tmp_path, capsys
):
    sweep = tmp_path / "sweep"
    shutil.copytree(quick_fig4 / "runs" / ALL_S0, sweep / ALL_S0)  # a run folder there
    done = restore_records(records, sweep)
    assert done["kept"] == [ALL_S0] and len(done["restored"]) == 7
    assert not (sweep / ALL_S0 / RECORD_FILE).exists()
    spec = fig4.fig4_spec(2 * fig4.QUICK_ENV_STEPS, 2, quick=True)  # a resumable change
    with pytest.raises(InputError, match="a run record at .* cannot train on"):
        run_sweep(spec, sweep, workers=1, progress=False)
    assert not (sweep / "needs_mode=own-s0" / "metrics.jsonl").exists()  # nothing started
    # Records of another spec are refused by name.
    other = fig4.fig4_spec(fig4.QUICK_ENV_STEPS, 2, quick=True, overrides={"gamma": 0.5})
    from needsrl.experiments.sweep import save_spec

    save_spec(other, tmp_path / "other")
    with pytest.raises(InputError, match="the spec differs .* base.gamma"):
        restore_records(records, tmp_path / "other")


def test_a_record_refuses_what_needs_its_network(records, tmp_path):
    run = _copy(records, tmp_path) / ALL_S0
    with pytest.raises(InputError, match="fig4_eval.json was made for .*'episodes': 2"):
        fig4.evaluations(run, episodes=3)  # another episode count: it must play again
    (run / "fig4b_frame.npz").write_bytes(b"torn")
    with pytest.raises(InputError, match="a run record .*fig4b_frame.npz is missing or unreadable"):
        fig4.paths_frame(run)
    with pytest.raises(InputError, match="a run record .* keeps no networks"):
        load_checkpoint(run)  # evaluate, render, contest, resume: all load it here
    with pytest.raises(InputError, match="are run records"):
        sweep_runs(run.parent)  # crossplay and Fig. 3 need every network
    with pytest.raises(InputError, match="holds a run record"):
        Trainer(TrainConfig(), run)  # a new run's log would mix with the record's
    other = TrainConfig(total_env_steps=fig4.QUICK_ENV_STEPS)
    with pytest.raises(InputError, match=f"{RECORD_FILE}: its config differs"):
        run_status(run, other)


def test_torn_record_files_are_refused_by_name(records, tmp_path):
    run = _copy(records, tmp_path) / ALL_S0
    log = (run / METRICS_GZ).read_bytes()
    (run / METRICS_GZ).write_bytes(log[: len(log) // 2])
    with pytest.raises(InputError, match="not a readable gzipped log"):
        fig4.read_curves(run, ["charts/team_return"])
    (run / METRICS_GZ).unlink()
    with pytest.raises(InputError, match="without its metrics.jsonl.gz"):
        read_record(run)
    (run / METRICS_GZ).write_bytes(gzip.compress(b""))
    (run / RECORD_FILE).write_text("{}")
    with pytest.raises(InputError, match="not a run record"):
        read_record(run)


def test_a_sweep_with_no_finished_run_archives_nothing(quick_fig4, tmp_path, capsys):
    # Only its spec would be there: a record of nothing.
    empty = tmp_path / "empty" / "runs"
    empty.mkdir(parents=True)
    shutil.copy(quick_fig4 / "runs" / "sweep.yaml", empty)
    assert archive_sweep(empty, tmp_path / "rec") == {"archived": [], "uncached": []}
    assert main(["archive", str(empty), "--out", str(tmp_path / "rec")]) == 0
    assert "nothing written" in capsys.readouterr().out
    assert not (tmp_path / "rec").exists()


def test_only_finished_runs_are_archived_and_no_train_draws_what_has_finished(
    quick_fig4, tmp_path, capsys
):
    part = tmp_path / "part"
    for name in (ALL_S0, "needs_mode=own-s0", "needs_mode=others-s0"):
        shutil.copytree(quick_fig4 / "runs" / name, part / "runs" / name)
    shutil.copy(quick_fig4 / "runs" / "sweep.yaml", part / "runs")
    args = ["reproduce", "fig4", "--out", str(part), "--no-train", *QUICK_FIG4]
    for name in ("fig4_eval.json", "fig4b_frame.npz"):
        (part / "runs" / "needs_mode=own-s0" / name).unlink()
    done = archive_sweep(part / "runs", tmp_path / "rec")
    assert done["uncached"] == ["needs_mode=own-s0"]  # the CLI lists it
    assert main(args) == 2  # None-Needs has no finished run
    assert "no finished run of none" in capsys.readouterr().err
    for name in ("fig4_eval.json", "fig4b_frame.npz"):  # but the others are evaluated
        assert (part / "runs" / "needs_mode=own-s0" / name).exists()
    none_s1 = "needs_mode=none-s1"
    shutil.copytree(quick_fig4 / "runs" / none_s1, part / "runs" / none_s1)
    assert main(args) == 0
    result = json.loads((part / "fig4.json").read_text())
    assert result["runs"]["none"] == [none_s1]
    assert {c["verdict"] for c in result["claims"]} == {"inconclusive"}  # one seed a variant
    assert not (part / "runs" / "needs_mode=all-s1").exists()  # nothing trained
    # A run whose own config asks for more than it trained is not archived.
    run = part / "runs" / ALL_S0
    (run / "config.yaml").write_text(
        (run / "config.yaml")
        .read_text()
        .replace(f"total_env_steps: {fig4.QUICK_ENV_STEPS}", "total_env_steps: 999999")
    )
    with pytest.raises(InputError, match="allowed: a finished run"):
        archive_run(run, tmp_path / "rec" / ALL_S0)


def test_fig3_refuses_a_sweep_whose_all_needs_runs_have_not_finished(quick_fig4, tmp_path):
    from needsrl.experiments.fig3 import all_needs_runs

    sweep = tmp_path / "sweep"
    shutil.copytree(quick_fig4 / "runs" / ALL_S0, sweep / ALL_S0)
    assert all_needs_runs(sweep) == [sweep / ALL_S0]
    cfg = sweep / ALL_S0 / "config.yaml"  # its budget raised: it has training left
    cfg.write_text(
        cfg.read_text().replace(f"total_env_steps: {fig4.QUICK_ENV_STEPS}", "total_env_steps: 9999")
    )
    with pytest.raises(InputError, match=f"{ALL_S0} not finished"):
        all_needs_runs(sweep)


def test_records_restore_into_a_sweep_folder_whose_spec_added_seeds(records, tmp_path):
    # The records were archived at seeds 0 and 1; the folder's spec has a seed 2 since
    # (partly trained there): the records fill in, and the folder keeps its longer spec.
    from needsrl.experiments.sweep import load_spec, save_spec

    spec = load_spec(records / SPEC_FILE)
    grown = dataclasses.replace(spec, seeds=(*spec.seeds, max(spec.seeds) + 1))
    sweep = tmp_path / "grown"
    save_spec(grown, sweep)
    done = restore_records(records, sweep)
    assert len(done["restored"]) == 8 and done["kept"] == []
    assert load_spec(sweep / SPEC_FILE) == grown
    # A folder whose spec differs in anything but added seeds is still refused by name.
    other = dataclasses.replace(grown, base={**grown.base, "gamma": 0.5})
    save_spec(other, tmp_path / "other")
    with pytest.raises(InputError, match="the spec differs .* base.gamma"):
        restore_records(records, tmp_path / "other")
