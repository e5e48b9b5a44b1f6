"""needsrl sweep: spec validation, cell names, local and Ray backends, skip, resume, refusal."""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
from pathlib import Path

import pytest

from needsrl.cli.main import main
from needsrl.configs import InputError, save_yaml
from needsrl.experiments.sweep import (
    SPEC_FILE,
    SUMMARY_FILE,
    SweepSpec,
    cell_name,
    has_more_seeds,
    load_spec,
    plan,
    run_sweep,
)
from needsrl.training.logger import read_metrics
from needsrl.training.trainer import Trainer

UPDATE = 20
"""Env-steps per update of TINY: one world, one 20-step episode."""
TINY = {
    "env.max_steps": 20,
    "env.n_obstacles": 9,
    "rollout_steps": 20,
    "seq_len": 10,
    "num_envs": 1,
    "minibatches": 1,
    "epochs": 1,
}
SPEC = SweepSpec(
    name="tiny",
    base={**TINY, "total_env_steps": 2 * UPDATE},
    grid={"team_agent.needs_mode": ["all", "own"]},
    seeds=(3,),
)
NAMES = ["needs_mode=all-s3", "needs_mode=own-s3"]
TIMING = ("perf/", "charts/SPS", "charts/agent_SPS")


def learned(record: dict) -> dict:
    """A metrics record without its wall-clock numbers (the rest is deterministic)."""
    return {k: v for k, v in record.items() if not k.startswith(TIMING)}


def curves(run_dir) -> list[dict]:
    return [learned(r) for r in read_metrics(run_dir)]


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The tiny sweep on the local pool with two workers: its folder and summary rows."""
    out = tmp_path_factory.mktemp("sweeps") / "local"
    return out, run_sweep(SPEC, out, workers=2, progress=False)


def write(tmp_path, text: str):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("grids: {gamma: [0.9]}\nseeds: [0]", "grids: unknown field of SweepSpec"),
        ("grid: {gamma: []}\nseeds: [0]", "grid.gamma: got []; allowed: a non-empty list"),
        ("grid: {gamma: 0.9}\nseeds: [0]", "grid.gamma: got 0.9"),
        ("seeds: [1, a]", "seeds[1]: got 'a'; allowed: an integer"),
        ("seeds: []", "seeds: got (); allowed: a non-empty list"),
        ("seeds: [1, 1]", "seeds: got [1, 1]; allowed: distinct"),
        ("base: {seed: 4}\nseeds: [0]", "base.seed: got 'seed'; allowed: set by seeds"),
        ("grid: {torch_threads: [2]}\nseeds: [0]", "grid.torch_threads"),
        ("base: {gamma: 0.9}\ngrid: {gamma: [0.8]}\nseeds: [0]", "grid.gamma"),
    ],
)
def test_a_bad_spec_is_refused_by_name(tmp_path, text, named):
    with pytest.raises(InputError, match="spec.yaml: ") as err:
        load_spec(write(tmp_path, text))
    assert named in str(err.value)


def test_a_bad_field_or_value_is_refused_before_any_run(tmp_path):
    with pytest.raises(InputError, match="missing.yaml: no sweep spec"):
        run_sweep(tmp_path / "missing.yaml", tmp_path / "out")
    cases = [
        ("grid: {team_agent.bogus: [1, 2]}\nseeds: [0]", "team_agent.bogus: unknown field"),
        ("base: {gammma: 0.9}\nseeds: [0]", "gammma: unknown field of TrainConfig"),
        ("grid: {gamma: [0.9, 7]}\nseeds: [0]", "cell gamma=7: gamma: got 7.0; allowed: 0 < gamma"),
    ]
    for text, named in cases:
        with pytest.raises(InputError) as err:
            run_sweep(write(tmp_path, text), tmp_path / "out", progress=False)
        assert named in str(err.value)
        assert not (tmp_path / "out").exists()  # refused before the sweep folder is made


def test_cell_names_are_readable_and_unique():
    assert cell_name({"team_agent.needs_mode": "own"}) == "needs_mode=own"
    assert cell_name({}) == "base"
    assert cell_name({"norm_adv": False, "max_minutes": None, "ent_coef": 0.01}) == (
        "norm_adv=false,max_minutes=null,ent_coef=0.01"
    )
    # Fields that share a last part keep their whole dotted key.
    both = {"team_agent.needs_mode": "own", "target_agent.needs_mode": "all"}
    assert cell_name(both) == "team_agent.needs_mode=own,target_agent.needs_mode=all"
    assert cell_name({"target_checkpoint": "runs/a b"}) == "target_checkpoint=runs_a_b"
    long = cell_name({"target_checkpoint": "x" * 300})
    assert len(long) < 140 and long != cell_name({"target_checkpoint": "x" * 301})
    assert [r.name for r in plan(SPEC)] == NAMES
    assert all(r.config.torch_threads == 1 and r.config.seed == 3 for r in plan(SPEC))
    clash = SweepSpec(grid={"select_target": ["a/b", "a_b"]}, seeds=(0,))
    with pytest.raises(InputError, match="both named 'select_target=a_b'"):
        plan(clash)


def test_local_sweep_finishes_and_a_rerun_skips_every_run(local):
    out, rows = local
    assert [r["run"] for r in rows] == NAMES
    assert all(r["finished"] and r["env_steps"] == 2 * UPDATE for r in rows)
    assert [r["values"] for r in rows] == [{"team_agent.needs_mode": m} for m in ("all", "own")]
    assert all(r["metrics"]["global_step"] == 2 * UPDATE and r["sweep"] == "tiny" for r in rows)
    summary = [json.loads(line) for line in (out / SUMMARY_FILE).read_text().splitlines()]
    assert summary == rows
    assert load_spec(out / SPEC_FILE) == SPEC
    before = {n: (out / n / "metrics.jsonl").stat().st_mtime_ns for n in NAMES}
    ckpts = {n: (out / n / "checkpoint.pt").stat().st_mtime_ns for n in NAMES}
    assert run_sweep(SPEC, out, workers=2, progress=False) == rows
    assert before == {n: (out / n / "metrics.jsonl").stat().st_mtime_ns for n in NAMES}
    assert ckpts == {n: (out / n / "checkpoint.pt").stat().st_mtime_ns for n in NAMES}


def test_an_interrupted_run_resumes_as_if_never_stopped(local, tmp_path):
    out = tmp_path / "sweep"
    own = plan(SPEC)[1]
    # The state a sweep stopped after one of own's two updates leaves behind.
    half = Trainer(dataclasses.replace(own.config, total_env_steps=UPDATE), out / own.name)
    half.run(progress=False)
    half.close()
    assert len(read_metrics(out / own.name)) == 1
    rows = run_sweep(SPEC, out, workers=1, progress=False)  # in this process, one by one
    assert all(r["finished"] for r in rows)
    for name in NAMES:  # the resumed run and the new one equal the pool's, record by record
        assert curves(out / name) == curves(local[0] / name)
    # A resumable field of the base may change (as on needsrl train --resume): both continue.
    more = dataclasses.replace(SPEC, base={**SPEC.base, "total_env_steps": 3 * UPDATE})
    rows = run_sweep(more, out, workers=1, progress=False)
    assert [r["env_steps"] for r in rows] == [3 * UPDATE] * 2


def test_a_changed_spec_is_refused_by_name(local):
    out = local[0]
    changes = {
        "seeds": dataclasses.replace(SPEC, seeds=(4, 3)),  # added, but not after the saved
        "grid.team_agent.needs_mode": dataclasses.replace(
            SPEC, grid={"team_agent.needs_mode": ["all", "none"]}
        ),
        "base.gamma, base.seq_len": dataclasses.replace(
            SPEC, base={**SPEC.base, "gamma": 0.8, "seq_len": 20}
        ),
    }
    saved = (out / SPEC_FILE).read_text()
    for named, spec in changes.items():
        with pytest.raises(InputError, match=f"differs from its sweep.yaml in {named};"):
            run_sweep(spec, out, progress=False)
    assert (out / SPEC_FILE).read_text() == saved


def test_only_trains_the_runs_named_and_seeds_may_be_added(local, tmp_path, capsys):
    out = tmp_path / "grown"
    shutil.copytree(local[0], out)
    grown = dataclasses.replace(SPEC, seeds=(3, 5))
    before = {n: (out / n / "checkpoint.pt").stat().st_mtime_ns for n in NAMES}
    rows = run_sweep(grown, out, workers=1, progress=False, only=["*=own-s5"])
    assert [r["run"] for r in rows] == [*NAMES, "needs_mode=all-s5", "needs_mode=own-s5"]
    assert [r["finished"] for r in rows] == [True, True, False, True]
    assert not (out / "needs_mode=all-s5").exists()  # not asked for
    assert before == {n: (out / n / "checkpoint.pt").stat().st_mtime_ns for n in NAMES}
    assert load_spec(out / SPEC_FILE) == grown
    with pytest.raises(InputError, match=r"--only: 'own-\*' matches no run of the sweep"):
        run_sweep(grown, out, progress=False, only=["own-*"])
    # A sweep of the old seeds that checked the folder before the grown one saved its spec
    # does not shrink the saved spec (and a later one is refused, as any changed spec is).
    assert has_more_seeds(out / SPEC_FILE, SPEC) and not has_more_seeds(out / SPEC_FILE, grown)
    with pytest.raises(InputError, match=r"seeds may be added after \[3, 5\]"):
        run_sweep(SPEC, out, progress=False)
    spec = tmp_path / "grown.yaml"
    save_yaml(grown, spec)
    args = ["sweep", str(spec), "--out", str(out), "--quiet", "--only", "needs_mode=all-*"]
    assert main(args) == 0
    assert "4 of 4 runs finished" in capsys.readouterr().out


def test_ray_backend_gives_the_local_results(local, tmp_path, monkeypatch):
    import ray  # no skip: CI installs the ray extra, and a missing one must fail here

    monkeypatch.delenv("RAY_ADDRESS", raising=False)  # a local instance: ray.init(num_cpus=2)
    rows = run_sweep(SPEC, tmp_path / "ray", workers=2, backend="ray", progress=False)
    assert not ray.is_initialized()  # the sweep shut down the instance it started
    for row, ref in zip(rows, local[1], strict=True):
        assert row["run"] == ref["run"] and row["finished"]
        assert learned(row["metrics"]) == learned(ref["metrics"])
        assert curves(tmp_path / "ray" / row["run"]) == curves(local[0] / row["run"])


def test_cli_sweep(local, tmp_path, capsys, monkeypatch):
    spec = tmp_path / "tiny.yaml"
    save_yaml(SPEC, spec)
    assert main(["sweep", str(spec), "--out", str(local[0]), "--quiet"]) == 0  # all finished
    assert "2 of 2 runs finished" in capsys.readouterr().out
    assert main(["sweep", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("needsrl sweep: error: ") and "nope.yaml" in err
    monkeypatch.setitem(sys.modules, "ray", None)  # as without the extra: import ray fails
    args = ["sweep", str(spec), "--out", str(tmp_path / "o"), "--backend", "ray", "--quiet"]
    assert main(args) == 2
    assert 'pip install -e ".[ray]"' in capsys.readouterr().err


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux ``/proc``)."""
    import os

    out = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if entry.isdigit() and int(fields[1]) == pid:
            out.append(int(entry))
    return out


@pytest.mark.parametrize(
    "to, signals", [("group", 1), ("group", 2), ("workers", 2), ("parent", 1), ("parent", 2)]
)
def test_sigint_to_the_process_group_starts_no_queued_run(tmp_path, to, signals):
    """Ctrl-C (or ``kill -INT -- -PGID``) stops the running runs after their update and
    starts none of the queued ones, though the pool had already handed them out; a second
    Ctrl-C stops the runs at once (keeping their last checkpoints), and starts none either,
    also when it reaches only the workers (the sweep's own process never saw a signal).
    Sent to the sweep's process alone, it stops the running runs after their update too,
    and a second one there cannot break the pool's shutdown (it hung the sweep once)."""
    import os
    import signal
    import subprocess
    import time

    spec = SweepSpec(
        name="stop",
        base={**TINY, "total_env_steps": 400 * UPDATE, "select_every": 0},
        grid={"team_agent.needs_mode": ["all", "own", "others", "none"]},
        seeds=(3,),
    )
    path = tmp_path / "spec.yaml"
    save_yaml(spec, path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "needsrl.cli.main", "sweep", str(path), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--workers", "2", "--quiet"], start_new_session=True)
    first = [out / n for n in ("needs_mode=all-s3", "needs_mode=own-s3")]
    deadline = time.monotonic() + 240
    while not all((d / "metrics.jsonl").is_file() for d in first):  # both inside Trainer.run
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.5)
    for k in range(signals):
        time.sleep(0.05 * k)  # the second lands inside the update the first let finish
        if to == "group":
            os.killpg(proc.pid, signal.SIGINT)
        elif to == "parent":
            os.kill(proc.pid, signal.SIGINT)
        else:  # the pool's workers (and its resource tracker, which ignores SIGINT)
            for child in _children(proc.pid):
                os.kill(child, signal.SIGINT)
    assert proc.wait(timeout=240) != 0
    if signals == 1 or to == "parent":
        assert all((d / "checkpoint.pt").is_file() for d in first)  # saved after their update
    for d in first:  # stopped within an update or two of the signal, not trained to 400
        assert len((d / "metrics.jsonl").read_text().splitlines()) < 50
    assert not (out / "needs_mode=others-s3").exists()
    assert not (out / "needs_mode=none-s3").exists()


SHIPPED_SPECS = sorted(Path(__file__).parent.parent.glob("specs/*.yaml"))


def test_every_shipped_spec_plans():
    # A spec under specs/ is a command the README or BENCHMARKS.md tells a user to run:
    # every run's config must build before anything trains.
    assert SHIPPED_SPECS, "no specs/*.yaml found beside tests/"
    for path in SHIPPED_SPECS:
        assert plan(load_spec(path), path), path
