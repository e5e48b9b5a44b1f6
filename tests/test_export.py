"""ONNX export: the exported encode/decide pairs against torch, and a control loop without it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from test_ppo import train_small

from needsrl.agents.runtime import to_torch
from needsrl.cli.main import main
from needsrl.deploy.onnx_team import OnnxTeam
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.evaluate import load_agents, load_run

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    train_small(root / "run")
    assert main(["export", str(root / "run"), "--out", str(root / "onnx")]) == 0
    return root / "run", root / "onnx"


def test_the_exported_team_decides_as_torch_does_step_after_step(exported):
    run, folder = exported
    cfg, ckpt = load_run(run)
    team = OnnxTeam(folder)
    agents = load_agents(cfg, ckpt, team.agents, run)
    assert team.agents == ["uav_0", "ugv_0", "target_0"]
    env = VectorTrackingEnv(cfg.env, 3, target_policy=None, autoreset=False)
    obs, _ = env.reset(seed=11)
    states, starts = agents.initial_states(3), torch.ones(3)
    team.reset(3)
    linked = 0
    with torch.inference_mode():
        for _ in range(cfg.env.max_steps):
            dec = agents.act({a: to_torch(obs[a]) for a in team.agents}, states, starts, True)
            out = team.step(obs)
            for a, d in dec.items():
                for key, ours in (("action", d.action), ("value", d.value), ("aligned", d.aligned)):
                    np.testing.assert_allclose(out[a][key], ours.numpy(), rtol=1e-5, atol=1e-5)
                np.testing.assert_allclose(team.states[a][0], d.state[0].numpy(), atol=1e-5)
            linked += int(obs["uav_0"]["comm"][:, 0].sum())
            states, starts = {a: d.state for a, d in dec.items()}, torch.zeros(3)
            obs, *_ = env.step({a: d.action.numpy() for a, d in dec.items()})
    env.close()
    assert linked > 0  # the same-step exchange was exercised


def test_the_manifest_names_every_input_and_bad_folders_are_refused(exported, tmp_path):
    _, folder = exported
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["agents"]["uav_0"]["observation"]["map"]["dtype"] == "uint8"
    assert manifest["agents"]["target_0"]["has_comm"] is False
    assert manifest["env"]["max_steps"] == 20  # the run's world (small()), for the example
    with pytest.raises(FileNotFoundError, match="manifest"):
        OnnxTeam(tmp_path)
    with pytest.raises(ValueError, match="agents"):
        OnnxTeam(folder, agents=["uav_1"])
    (tmp_path / "file").write_text("x")
    assert main(["export", str(exported[0]), "--out", str(tmp_path / "file")]) == 2


def test_the_example_control_loop_runs_without_torch(exported):
    _, folder = exported
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "onnx_control_loop.py"), str(folder)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "torch loaded: False" in done.stdout
