"""needsrl against BenchMARL's IPPO and MAPPO: the BenchMARL actor, its saved policies, and
the reproduce pipeline on a tiny budget (the torchrl extra with BenchMARL; CI installs it)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from needsrl.cli.main import main
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments import baselines, baselines_benchmarl, baselines_scores
from needsrl.experiments.episodes import play_episodes
from needsrl.interop.benchmarl_eval import (
    BenchmarlActor,
    load_experiment,
    read_policies,
    save_policies,
)
from needsrl.interop.benchmarl_task import TrackingTask, env_config, make_experiment

MAX_STEPS = 10
SETTINGS = {
    # 2 worlds x 10 steps a batch, 2 batches: weights that moved away from their start.
    "algorithm": "ippo",
    "seed": 0,
    "env_steps": 4 * MAX_STEPS,
    "env": {"max_steps": MAX_STEPS, "n_obstacles": 9},
    "model": "mlp",
    "frames_per_batch": 2 * MAX_STEPS,
    "n_envs": 2,
    "experiment": {"on_policy_n_minibatch_iters": 1, "on_policy_minibatch_size": MAX_STEPS},
    "algorithm_overrides": {"lmbda": 0.95},
}
SEED = 123


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny trained IPPO experiment (every robot learns) and its saved policies."""
    folder = tmp_path_factory.mktemp("ippo")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        exp = make_experiment(**SETTINGS, folder=folder)
        exp.run()
    finally:
        torch.set_num_threads(threads)
    save_policies(exp, folder / "policies.pt", SETTINGS, {"note": "test"})
    return exp, folder / "policies.pt"


class Recorder:
    """An actor that keeps every action another actor chose."""

    def __init__(self, actor):
        self.actor, self.actions = actor, []

    def reset(self, env, seed):
        self.actor.reset(env, seed)

    def __call__(self, obs):
        out = self.actor(obs)
        self.actions.append(out)
        return out

    def stacked(self):
        return {a: np.concatenate([x[a] for x in self.actions]) for a in self.actions[0]}


def _play(actor, episodes=1, target_policy=None, num_envs=1):
    env = VectorTrackingEnv(
        env_config(SETTINGS["env"]), num_envs, target_policy=target_policy, autoreset=False
    )
    rec = Recorder(actor)
    try:
        log = play_episodes(env, episodes, rec, SEED)
    finally:
        env.close()
    return log, rec.stacked()


def _benchmarl_rollout(exp, groups, task_config):
    """One episode in BenchMARL's own env (the task's env function and transforms), seeded
    as needsrl's episode, with the policies' deterministic actions."""
    task = TrackingTask.TRACKING.get_task({**SETTINGS["env"], **task_config})
    raw = task.get_env_fun(1, True, 0, "cpu")()
    env = TransformedEnv(raw, Compose(*task.get_env_transforms(raw)))
    policies = [exp.algorithm.get_policy_for_loss(g) for g in groups]

    def policy(td):
        for p in policies:
            td = p(td)
        return td

    try:
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            td = env.reset(seed=SEED)
            roll = env.rollout(MAX_STEPS, policy=policy, auto_reset=False, tensordict=td)
    finally:
        env.close()
    actions = {g: roll[g, "action"] for g in groups}  # the batched env's: [1, T, 1, 2]
    return {exp.group_map[g][0]: a.reshape(MAX_STEPS, 2).numpy() for g, a in actions.items()}


def test_the_actor_plays_the_benchmarl_policies_deterministic_actions(trained):
    exp, _ = trained
    groups = ["uav", "ugv", "target"]
    log, mine = _play(BenchmarlActor(exp, groups))
    theirs = _benchmarl_rollout(exp, groups, {})
    serial = _benchmarl_rollout(exp, groups, {"envs": "serial"})  # TorchRL's own wrapper
    for agent, actions in serial.items():
        np.testing.assert_array_equal(theirs[agent], actions)
    assert set(mine) == set(theirs) == {"uav_0", "ugv_0", "target_0"}
    for agent, actions in theirs.items():
        assert actions.shape == (MAX_STEPS, 2)
        np.testing.assert_array_equal(mine[agent], actions)
        assert np.ptp(actions, axis=0).max() > 0  # not one constant action
    # The team alone against a scripted target (the target's map is then no observation).
    _, mine = _play(BenchmarlActor(exp), target_policy="evasive")
    theirs = _benchmarl_rollout(exp, ["uav", "ugv"], {"target_policy": "evasive"})
    assert set(mine) == set(theirs) == {"uav_0", "ugv_0"}
    for agent, actions in theirs.items():
        np.testing.assert_array_equal(mine[agent], actions)


def test_saved_policies_play_the_same_episodes_after_loading(trained):
    exp, path = trained
    before, acts_before = _play(
        BenchmarlActor(exp), episodes=3, target_policy="evasive", num_envs=2
    )
    loaded = load_experiment(path)
    after, acts_after = _play(
        BenchmarlActor(loaded), episodes=3, target_policy="evasive", num_envs=2
    )
    assert after.summary() == before.summary() and before.summary()["episodes"] == 3
    for agent in acts_before:
        np.testing.assert_array_equal(acts_after[agent], acts_before[agent])
    assert loaded.total_frames == exp.total_frames == SETTINGS["env_steps"]
    saved = read_policies(path)
    assert saved["settings"] == SETTINGS and saved["meta"] == {"note": "test"}
    # The weights came from the file: the same settings untrained play otherwise.
    fresh = make_experiment(**SETTINGS, folder=path.parent / "fresh")
    fresh.close()
    _, acts_fresh = _play(BenchmarlActor(fresh), episodes=3, target_policy="evasive", num_envs=2)
    assert not np.array_equal(acts_fresh["uav_0"], acts_before["uav_0"])


def test_bad_saved_policies_and_groups_are_refused_by_name(trained, tmp_path):
    exp, path = trained
    with pytest.raises(InputError, match="nothing.pt: no saved BenchMARL policies"):
        load_experiment(tmp_path / "nothing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(InputError, match="junk.pt: not a file of saved BenchMARL policies"):
        load_experiment(junk)
    other = tmp_path / "other.pt"
    torch.save({"format": "something else"}, other)
    with pytest.raises(InputError, match="other.pt: format 'something else'; expected"):
        load_experiment(other)
    data = read_policies(path)
    key = next(k for k, v in data["groups"]["ugv"].items() if isinstance(v, torch.Tensor))
    data["groups"]["ugv"][key] = torch.zeros(3, 3)
    bad = tmp_path / "bad.pt"
    torch.save(data, bad)
    with pytest.raises(InputError, match=rf"bad.pt: ugv's policy: {key} has shape \(3, 3\)"):
        load_experiment(bad)
    with pytest.raises(InputError, match="settings.algorithm: got 'mappo'"):
        save_policies(exp, tmp_path / "x.pt", {**SETTINGS, "algorithm": "mappo"})
    with pytest.raises(InputError, match="settings: got \\['lr'\\]"):
        save_policies(exp, tmp_path / "x.pt", {**SETTINGS, "lr": 1.0})
    with pytest.raises(InputError, match="groups: got \\['dog'\\]"):
        BenchmarlActor(exp, ["dog"])
    with pytest.raises(InputError, match="groups: target plays target_0, which this env"):
        _play(BenchmarlActor(exp, ["target"]), target_policy="evasive")
    # A comparison folder made with other settings is refused, naming old and new values;
    # a raised budget retrains, a lowered one is refused.
    settings = baselines.benchmarl_settings("ippo", 0, SETTINGS["env_steps"])
    saved = {**settings, "n_envs": 2}
    folder = tmp_path / "run"
    folder.mkdir()
    save_policies(exp, folder / baselines_scores.POLICY_FILE, {**saved, "env": SETTINGS["env"]})
    with pytest.raises(InputError, match="trained with other settings \\(env: .*; n_envs: 2 -> 10"):
        baselines_benchmarl.benchmarl_finished(folder, settings)
    save_policies(exp, folder / baselines_scores.POLICY_FILE, {**settings, "env_steps": 10})
    assert not baselines_benchmarl.benchmarl_finished(folder, settings)
    save_policies(exp, folder / baselines_scores.POLICY_FILE, {**settings, "env_steps": 10**9})
    with pytest.raises(InputError, match="--env-steps: got .* trained to 1,000,000,000"):
        baselines_benchmarl.benchmarl_finished(folder, settings)
    save_policies(exp, folder / baselines_scores.POLICY_FILE, settings)
    assert baselines_benchmarl.benchmarl_finished(folder, settings)


def test_reproduce_baselines_quick_writes_the_report_and_resumes(tmp_path, monkeypatch, capfd):
    out = tmp_path / "baselines"
    args = ["reproduce", "baselines", "--out", str(out), "--quick", "--seeds", "2"]
    assert main([*args, "--workers", "1", "--quiet"]) == 0
    console = capfd.readouterr()
    log = (out / "benchmarl" / "ippo-s0" / baselines_benchmarl.LOG_FILE).read_text()
    for mark in ("it/s", "[torchrl]"):  # BenchMARL's progress bar, TorchRL's logger
        assert mark in log and mark not in console.out + console.err, mark
    for name in ("baselines.md", "baselines.json", "curves.png"):
        assert (out / name).stat().st_size > 0, name
    result = json.loads((out / "baselines.json").read_text())
    assert set(result["summary"]) == {*baselines_scores.TARGETS, baselines_scores.TEAM}
    for methods in result["summary"].values():
        assert set(methods) == set(baselines.METHODS)
        for stats in methods.values():
            s = stats["success_rate"]
            assert len(s["seeds"]) == 2 and s["low"] <= s["mean"] <= s["high"]
    assert result["setting"]["needsrl"]["sparring_fraction"] == 0.0
    assert result["setting"]["benchmarl"]["env"] == baselines.QUICK_ENV
    for m in baselines.METHODS:
        assert all(r["env_steps"] == baselines.QUICK_ENV_STEPS for r in result["runs"][m])
        assert len(result["curves"][m]["mean"]) > 0
    report = (out / "baselines.md").read_text()
    assert "BenchMARL IPPO" in report and "BenchMARL MAPPO" in report and "evasive" in report

    # Again: nothing is trained or evaluated twice.
    def fail(*a, **k):
        pytest.fail("trained or evaluated again")

    monkeypatch.setattr(baselines, "train_benchmarl", fail)
    for name in ("evaluate_run", "play_episodes"):
        monkeypatch.setattr(baselines_scores, name, fail)
    metrics = out / "needsrl" / "base-s0" / "metrics.jsonl"
    before = metrics.read_text()
    assert main([*args, "--workers", "1", "--quiet"]) == 0
    assert metrics.read_text() == before
    assert json.loads((out / "baselines.json").read_text())["summary"] == result["summary"]
    # An unfinished BenchMARL run (no saved policies) trains again from scratch, alone.
    monkeypatch.undo()
    trainings = []
    real = baselines.train_benchmarl
    monkeypatch.setattr(baselines, "train_benchmarl", lambda *a: trainings.append(a[0]) or real(*a))
    (out / "benchmarl" / "ippo-s1" / baselines_scores.POLICY_FILE).unlink()
    (out / "benchmarl" / "ippo-s1" / "stale").write_text("")
    assert main([*args, "--workers", "1", "--quiet"]) == 0
    assert trainings == [str(out / "benchmarl" / "ippo-s1")]
    assert not (out / "benchmarl" / "ippo-s1" / "stale").exists()
    assert main([*args, "--seeds", "1"]) == 2  # intervals need two seeds
    lower = str(baselines.QUICK_ENV_STEPS // 2)  # finished needsrl runs would count as done
    assert main([*args, "--env-steps", lower]) == 2
    assert "--env-steps: got 40" in capfd.readouterr().err
    assert main([*args, "--scenario", "occluded"]) == 2  # fig4's option
    assert main(args[:-3] + ["--seeds", "2"]) == 2  # not --quick: another needsrl sweep


def test_a_comparison_trained_in_parts_on_two_machines_reports_from_records(
    tmp_path, monkeypatch, capfd
):
    """Part of the runs on one machine (``--only``), their records carried to another
    (``archive`` / ``restore``), the rest trained there: the report holds the first
    machine's evaluations and curves, nothing trained or evaluated twice."""
    from needsrl.experiments import baselines_records

    first, records, second = tmp_path / "first", tmp_path / "records", tmp_path / "second"
    args = ["reproduce", "baselines", "--quick", "--seeds", "2", "--workers", "1", "--quiet"]
    only = ["--only", "ippo-*", "needsrl-s0", "mappo-s0"]
    assert main([*args, "--out", str(first), *only]) == 0
    assert "4 of 6 runs finished" in capfd.readouterr().out
    assert not (first / "baselines.json").exists()  # the report waits for every run
    assert not (first / "progress.md").exists()  # --only: another lane may hold the rest
    # Without --only: the finished runs' scores, a row a run, until the report is written;
    # from the runs' cached evaluations, none played again.
    for name in ("evaluate_run", "play_episodes"):
        monkeypatch.setattr(baselines_scores, name, lambda *a, **k: pytest.fail("scored again"))
    assert main([*args, "--out", str(first), "--no-train"]) == 0
    console = capfd.readouterr().out
    assert "4 of 6 runs finished" in console and "progress.md" in console
    rows = {
        line.split(" | ")[0][2:]: line.split(" | ")
        for line in (first / "progress.md").read_text().splitlines()
        if line.startswith("| ") and "-s" in line.split(" | ")[0]
    }
    assert sorted(rows) == ["ippo-s0", "ippo-s1", "mappo-s0", "needsrl-s0"]
    cached = json.loads((first / "benchmarl/ippo-s1" / baselines_scores.EVAL_FILE).read_text())
    evasive = cached["record"]["evaluations"]["evasive"]
    assert rows["ippo-s1"][3] == f"{evasive['success_rate']:.2f} / {evasive['team_return']:.1f}"
    assert "waits for mappo-s1, needsrl-s1" in (first / "progress.md").read_text()
    monkeypatch.undo()
    # Stopped between training and scoring: a record of it could never be scored.
    (first / "benchmarl" / "mappo-s0" / baselines_scores.EVAL_FILE).unlink()
    assert main(["archive", str(first), "--out", str(records)]) == 0
    assert "left out, no evaluations yet: benchmarl/mappo-s0" in capfd.readouterr().out
    assert (records / "benchmarl" / "ippo-s1" / baselines_records.BENCHMARL_RECORD).is_file()
    assert not (records / "benchmarl" / "mappo-s0").exists()
    assert not list(records.rglob("*.pt")), "records keep no networks"
    assert not (records / "needsrl" / "base-s1").exists()  # not trained: nothing to keep

    # The second machine holds an unfinished BenchMARL run: it cannot resume, the record wins.
    (second / "benchmarl" / "ippo-s0").mkdir(parents=True)
    (second / "benchmarl" / "ippo-s0" / "stale").write_text("")
    assert main(["restore", str(records), "--into", str(second)]) == 0
    assert not (second / "benchmarl" / "ippo-s0" / "stale").exists()
    assert main([*args, "--out", str(second), "--no-train"]) == 0
    assert "| ippo-s1 |" in (second / "progress.md").read_text()  # scored from its record
    trained = []
    real = baselines.train_benchmarl
    monkeypatch.setattr(baselines, "train_benchmarl", lambda *a: trained.append(a[0]) or real(*a))
    assert main([*args, "--out", str(second)]) == 0
    assert sorted(Path(t).name for t in trained) == ["mappo-s0", "mappo-s1"]
    assert not (second / "needsrl" / "base-s0" / "checkpoint.pt").exists()  # still a record
    result = json.loads((second / "baselines.json").read_text())
    assert not (second / "progress.md").exists()  # superseded by the report
    for m, s, folder in [("ippo", 1, "benchmarl/ippo-s1"), ("needsrl", 0, "needsrl/base-s0")]:
        cached = json.loads((first / folder / baselines_scores.EVAL_FILE).read_text())["record"]
        assert result["runs"][m][s]["evaluations"] == cached["evaluations"], folder
    steps, values = baselines_records.benchmarl_curve(first / "benchmarl" / "ippo-s0")
    restored = baselines_records.benchmarl_curve(second / "benchmarl" / "ippo-s0")
    np.testing.assert_array_equal(restored[0], steps)
    np.testing.assert_array_equal(restored[1], values)

    # A record cannot be scored again (no networks), and bad requests are refused by name.
    capfd.readouterr()
    assert main([*args, "--out", str(second), "--episodes", "3"]) == 2
    assert "a run record (no networks)" in capfd.readouterr().err
    assert main([*args, "--out", str(second), "--only", "dqn-*"]) == 2
    assert "matches no run of the comparison" in capfd.readouterr().err
    assert main([*args, "--out", str(second), "--only", "ippo-s0", "--no-train"]) == 2
    assert main(["reproduce", "fig4", "--out", str(tmp_path / "f"), "--only", "x"]) == 2
    # A run another process trains (another lane's --only) is left to it, not restarted.
    from needsrl.training.run_lock import RunLock

    held = RunLock(tmp_path / "held" / "benchmarl" / "ippo-s0")
    monkeypatch.setattr(baselines, "train_benchmarl", lambda *a: pytest.fail("trained"))
    try:
        assert main([*args, "--out", str(tmp_path / "held"), "--only", "ippo-s0"]) == 0
    finally:
        held.release()
    assert "0 of 6 runs finished" in capfd.readouterr().out
    # Nothing finished there: a record of it would hold only the spec, so none is written.
    assert main(["archive", str(tmp_path / "held"), "--out", str(tmp_path / "held-rec")]) == 0
    assert "nothing written" in capfd.readouterr().out
    assert not (tmp_path / "held-rec").exists()
    torn = records / "benchmarl" / "ippo-s0" / baselines_records.BENCHMARL_RECORD
    torn.write_text('{"format": "needsrl-benchmarl-record-1", "settings": ')
    capfd.readouterr()
    assert main(["restore", str(records), "--into", str(tmp_path / "third")]) == 2
    assert f"{torn}: not a BenchMARL run record" in capfd.readouterr().err


def test_a_benchmarl_run_finished_or_held_elsewhere_is_left_as_it_is(trained, tmp_path):
    """A job planned before another process finished (or while it trains) the same run
    neither empties nor trains it."""
    from needsrl.training.run_lock import RunLock

    folder = tmp_path / "ippo-s0"
    folder.mkdir()
    (folder / baselines_scores.POLICY_FILE).write_bytes(trained[1].read_bytes())
    before = (folder / baselines_scores.POLICY_FILE).read_bytes()
    assert baselines_benchmarl.train_benchmarl(str(folder), SETTINGS) == {"elsewhere": True}
    assert (folder / baselines_scores.POLICY_FILE).read_bytes() == before
    held, lock = tmp_path / "held", RunLock(tmp_path / "held")
    (held / "partial").write_text("")
    try:
        assert baselines_benchmarl.train_benchmarl(str(held), SETTINGS) == {"elsewhere": True}
    finally:
        lock.release()
    assert (held / "partial").exists()
