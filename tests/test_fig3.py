"""Fig. 3: fixed need shares on a grid, their trajectories' distance and tracked fraction."""

from __future__ import annotations

import json

import pytest
import torch
from test_ppo import train_small

from needsrl.agents.config import AgentConfig
from needsrl.agents.networks import FixedNeeds
from needsrl.configs import InputError
from needsrl.env.core import acting_robots
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import NetworkActor
from needsrl.experiments.evaluate import EVAL_SEED, evaluate_run, load_agents, load_run
from needsrl.experiments.fig3 import QUICK_GRID, Fig3Grid, all_needs_runs, run_fig3
from needsrl.experiments.trajectories import mean_path_distance, play_paths

GRID = Fig3Grid(firsts=(0.2,))
"""Three rows (E, R, G held at 0.1), one column: 3 cells per panel."""


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    # evaluate_run, unlike run_fig3, keeps torch's threads; on a busy 2-core machine two
    # threads per tiny batch are several times slower than one.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    train_small(root / "needs_mode=all-s1", seed=1)
    train_small(root / "needs_mode=all-s2", seed=2)
    train_small(root / "needs_mode=own-s1", seed=1, team_agent=AgentConfig(needs_mode="own"))
    return root


@pytest.fixture(scope="module")
def runs(sweep):
    return [sweep / "needs_mode=all-s1", sweep / "needs_mode=all-s2"]


@pytest.fixture(scope="module")
def fig(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("fig3")
    return out, run_fig3(runs, out, episodes=2, grid=GRID, progress=False)


def test_files_grid_and_the_reference(fig):
    out, result = fig
    for name in ("fig3a.png", "fig3b.png", "fig3.json", "fig3.md"):
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "fig3.json").read_text()) == result
    assert result["reference"]["path_distance"] == 0.0
    assert result["reference"]["per_run"]["path_distance"] == [0.0, 0.0]
    for p, fix in (("3a", "fix_others"), ("3b", "fix_own")):
        panel = result["panels"][p]
        assert panel["intervention"] == fix
        assert [c["held"] for c in panel["cells"]] == ["E", "R", "G"]
        assert [c["shares"] for c in panel["cells"]] == [
            [0.1, 0.2, 0.7],
            [0.2, 0.1, 0.7],
            [0.2, 0.7, 0.1],
        ]
    md = (out / "fig3.md").read_text()
    assert md.count("| reference | - | - | - | 0.00 [0.00, 0.00] |") == 2
    assert "| R | 0.2 | 0.1 | 0.7 |" in md


def test_a_cell_equals_an_independent_evaluation(fig, runs):
    _, result = fig
    run = runs[1]
    for p, fix, k in (("3a", "fix_others", 1), ("3b", "fix_own", 2)):
        cell = result["panels"][p]["cells"][k]
        alone = evaluate_run(run, episodes=2, **{fix: cell["shares"]})
        for m in ("tracked_fraction", "success_rate", "team_return"):
            assert cell["per_run"][m][1] == pytest.approx(alone[m]), (p, m)
    # The path distance, from networks built with the intervention (not swapped into them).
    cfg, ckpt = load_run(run)
    cell = result["panels"]["3a"]["cells"][1]
    paths = []
    for fixed in (None, FixedNeeds(others=torch.tensor(cell["shares"]))):
        agents = load_agents(cfg, ckpt, acting_robots(cfg.env, None), run, fixed)
        env = VectorTrackingEnv(cfg.env, 2, autoreset=False)
        try:
            paths.append(play_paths(env, 2, NetworkActor(agents), EVAL_SEED)[1])
        finally:
            env.close()
    distance = float(mean_path_distance(paths[1], paths[0]).mean())
    assert distance > 0  # the intervention moves the team at all: the check has teeth
    assert cell["per_run"]["path_distance"][1] == pytest.approx(distance)


def test_the_same_call_writes_the_same_json(fig, runs, tmp_path):
    out, _ = fig
    run_fig3(runs, tmp_path, episodes=2, grid=GRID, progress=False)
    assert (tmp_path / "fig3.json").read_text() == (out / "fig3.json").read_text()


def test_quick_against_a_scripted_target(runs, tmp_path):
    result = run_fig3(runs[:1], tmp_path, episodes=9, quick=True, target="evasive", progress=False)
    assert result["episodes"] == 2 and result["target"] == "evasive"
    assert result["grid"]["firsts"] == list(QUICK_GRID.firsts)
    assert len(result["panels"]["3b"]["cells"]) == 3 * len(QUICK_GRID.firsts)


def test_a_sweeps_all_needs_runs(sweep, runs):
    assert all_needs_runs(sweep) == runs


def test_bad_inputs_are_refused_by_name(sweep, runs, tmp_path):
    with pytest.raises(InputError, match="^runs: .*does not exist"):
        run_fig3([tmp_path / "nowhere"], tmp_path)
    with pytest.raises(InputError, match="^runs: .*needs_mode 'own'; allowed: \\('all',\\)"):
        run_fig3([runs[0], sweep / "needs_mode=own-s1"], tmp_path)
    with pytest.raises(InputError, match="^runs: none given"):
        run_fig3([], tmp_path)
    with pytest.raises(InputError, match="^episodes:"):
        run_fig3(runs, tmp_path, episodes=0)
    with pytest.raises(InputError, match="^target:"):
        run_fig3(runs, tmp_path, target="nobody")
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="^out:"):
        run_fig3(runs, tmp_path / "file")
    for field, kwargs in (
        ("held", {"held": 1.0}),
        ("held", {"held": float("nan")}),
        ("firsts", {"firsts": (0.95,)}),
        ("firsts", {"firsts": ()}),
        ("firsts", {"firsts": (0.2, 0.2)}),
        ("rows", {"rows": ("E", "X")}),
    ):
        with pytest.raises(InputError, match=f"^grid.{field}:"):
            Fig3Grid(**kwargs)
    with pytest.raises(InputError, match="^grid:"):
        run_fig3(runs, tmp_path, grid={"held": 0.1})
