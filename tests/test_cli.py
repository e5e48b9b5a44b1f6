"""The needsrl command line end to end on tiny configs: train, resume, evaluate, render."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from needsrl.cli.main import main
from needsrl.training.checkpoint import load_checkpoint

TINY = [
    "env.max_steps=20",
    "rollout_steps=20",
    "seq_len=10",
    "num_envs=2",
    "minibatches=2",
    "epochs=1",
]


def test_train_resume_evaluate_render(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--out", str(run), "--quiet", *TINY, "total_env_steps=40"]) == 0
    assert (run / "config.yaml").exists() and (run / "metrics.jsonl").exists()
    assert main(["train", "--out", str(run), "--quiet", *TINY]) == 2  # refuses to overwrite
    assert "already holds a run" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "--quiet", "total_env_steps=80"]) == 0
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 2
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "3", "--target", "evasive", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert [r["actions"] for r in results] == ["mean", "sampled"]
    assert all(r["episodes"] == 3 and 0 <= r["success_rate"] <= 1 for r in results)
    assert all(r["seed"] == 1_000_000 for r in results)  # EVAL_SEED, the contest's episodes
    fresh = ["evaluate", str(run), "--episodes", "3", "--target", "evasive", "--actions", "mean"]
    assert main([*fresh, "--seed", "1000100", "--json", "--per-episode"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["seed"] == 1_000_100
    each = result["per_episode"]  # the episodes behind the means, in order
    assert all(len(v) == 3 for v in each.values())
    assert np.mean(each["success"]) == pytest.approx(result["success_rate"])
    assert np.mean(each["team_return"]) == pytest.approx(result["team_return"])
    assert main([*fresh, "--per-episode"]) == 2
    assert "--per-episode: allowed only with --json" in capsys.readouterr().err
    # Episodes that replay the run's first training worlds (seed 0 on, 2 worlds) or the
    # validation worlds that pick best.pt (2,000,000 on) are refused, named.
    assert main([*fresh, "--seed", "1"]) == 2
    assert "seed: episodes 1 to 3 overlap the run's training worlds" in capsys.readouterr().err
    assert main([*fresh, "--seed", "1999999"]) == 2
    assert "overlap the run's validation worlds" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse refuses it before the command runs
        main([*fresh, "--seed", "-1"])
    assert "--seed: got '-1'; allowed: an integer >= 0" in capsys.readouterr().err
    assert (
        main(["render", "--run", str(run), "--out", str(tmp_path / "gif"), "--target", "evasive"])
        == 0
    )
    assert (tmp_path / "gif" / "episode.gif").exists()


def test_frozen_target_plays_a_checkpoint_and_is_not_trained(tmp_path):
    first = tmp_path / "first"
    assert main(["train", "--out", str(first), "--quiet", *TINY, "total_env_steps=40"]) == 0
    second = tmp_path / "second"
    args = ["target=frozen", f"target_checkpoint={first}", "total_env_steps=40"]
    assert main(["train", "--out", str(second), "--quiet", *TINY, *args]) == 0
    a = load_checkpoint(first)["networks"]["target_0"]
    b = load_checkpoint(second)["networks"]["target_0"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert "target_0" not in load_checkpoint(second)["optimizers"]


def test_bad_input_gives_one_clear_line(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "r"), "--quiet", "gamma=7"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("needsrl train: error: gamma") and "Traceback" not in err
    assert main(["render", "--out", str(tmp_path), "uav.obs_range=-1"]) == 2
    assert "uav.obs_range" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "missing")]) == 2


def test_a_bug_keeps_its_traceback(monkeypatch):
    """Only the project's InputError becomes one line; a ValueError from a bug propagates."""
    from needsrl.cli import evaluate as cli

    def broken(args):
        raise ValueError("an internal bug, not bad input")

    monkeypatch.setattr(cli, "cmd_evaluate", broken)
    with pytest.raises(ValueError, match="internal bug"):
        main(["evaluate", "anything"])


def test_no_command_prints_pybullet_s_banner():
    import subprocess
    import sys

    # A fresh interpreter: this one has loaded pybullet already.
    argv = ["evaluate", "--team", "greedy_pursuit", "--target", "evasive", "--episodes", "1"]
    code = f"from needsrl.cli.main import main; raise SystemExit(main({argv!r}))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "success" in done.stdout
    assert "pybullet build time" not in done.stderr + done.stdout
