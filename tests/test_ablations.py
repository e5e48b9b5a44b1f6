"""Ablations change the team alone; the networks read what the team sends; evaluation-time
needs interventions (Fig. 3); evaluation and rendering share one episode loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from test_ppo import small

from needsrl import EnvConfig, make_env, make_vector_env
from needsrl.agents.config import AgentConfig
from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.cli.main import main
from needsrl.configs import apply_overrides
from needsrl.training.trainer import Trainer


@pytest.fixture(scope="module")
def batch():
    env = make_vector_env(EnvConfig(), 4)
    obs, _ = env.reset(seed=0)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    env.close()
    return spaces, obs


@pytest.mark.parametrize(
    "change", [{"team_agent.needs_mode": "none"}, {"team_agent.feature_dim": 32}]
)
def test_a_team_ablation_leaves_the_target_identical(tmp_path, change):
    base = Trainer(small(), tmp_path / "all")
    ablated = Trainer(apply_overrides(small(), change), tmp_path / "none")
    assert ablated.cfg.target_agent == base.cfg.target_agent == AgentConfig()
    a, b = base.agents.networks["target_0"], ablated.agents.networks["target_0"]
    assert a.config == b.config
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    # The same observation gives the target the same decision input and action ...
    obs = {k: torch.from_numpy(v) for k, v in base.obs["target_0"].items()}
    for k, v in base.obs["target_0"].items():  # the same worlds: the same first inputs
        assert np.array_equal(ablated.obs["target_0"][k], v), k
    with torch.inference_mode():
        for net in (a, b):
            net.eval()
        fa = a.encode(obs, a.initial_state(2), torch.ones(2))
        fb = b.encode(obs, b.initial_state(2), torch.ones(2))
        assert torch.equal(fa[0], fb[0]) and torch.equal(fa[2], fb[2])
        # ... while the team's network reads no needs in the needs ablation.
        team = {k: torch.from_numpy(v) for k, v in base.obs["uav_0"].items()}
        changed = dict(team, own_needs=team["own_needs"] + 1.0)
        net = ablated.agents.networks["uav_0"]
        if change.get("team_agent.needs_mode") == "none":
            assert torch.equal(net.embed(team), net.embed(changed))
    base.close()
    ablated.close()


@pytest.mark.parametrize("mode", ["all", "own", "fixed_own", "fixed_others"])
def test_the_teammates_needs_change_the_decision_input(batch, mode):
    spaces, obs = batch
    fixed = (0.2, 0.3, 0.5) if mode.startswith("fixed") else None
    agents = NeedsAgents(spaces, AgentConfig(needs_mode=mode, fixed_shares=fixed), list(spaces))
    net = agents.networks["uav_0"]
    uav = to_torch(obs["uav_0"])
    assert (uav["comm"][:, 0] == 1).all(), "the test needs a linked team"
    other = dict(uav, comm=uav["comm"].clone())
    other["comm"][:, 1:7] += torch.tensor([-1.0, 0.3, 0.5, 0.2, -0.1, -0.1])  # mate's needs
    own_raw = dict(uav, own_needs=uav["own_needs"].clone())
    own_raw["own_needs"][:, :3] -= 1.0
    with torch.inference_mode():
        base = net.embed(uav)
        assert not torch.allclose(base, net.embed(other))
        assert not torch.allclose(base, net.embed(own_raw))


@pytest.mark.parametrize("mode", ["others", "none"])
def test_ablations_without_own_needs_read_none(batch, mode):
    spaces, obs = batch
    agents = NeedsAgents(spaces, AgentConfig(needs_mode=mode), list(spaces))
    uav = to_torch(obs["uav_0"])
    other = dict(uav, comm=uav["comm"].clone())
    other["comm"][:, 1:7] += 0.5
    with torch.inference_mode():
        assert torch.equal(
            agents.networks["uav_0"].embed(uav), agents.networks["uav_0"].embed(other)
        )


def test_the_target_can_get_needs_from_what_it_senses():
    from needsrl.needs import erg

    paper, sensed = make_env(), make_env(target_needs="sensed")
    po, pinfo = paper.reset(seed=0)
    so, _ = sensed.reset(seed=0)
    growth = np.array([pinfo["uav_0"]["needs"][2], pinfo["ugv_0"]["needs"][2]])
    assert growth[0] > -1, "the UAV sees the target at the start"
    # Paper: N_R_T = -(N_G_A + N_G_G) reveals the UAV, which the target's camera never sees.
    assert po["target_0"]["own_needs"][1] == pytest.approx(-growth.sum())
    # Sensed: the UAV's term is -1 (unseen); the UGV's is Eq. 3 if the target sees it.
    sees_ugv = bool(so["target_0"]["vector"][6])
    cfg = sensed.core.config
    d = np.hypot(
        *(sensed.world_state().positions["ugv_0"] - sensed.world_state().positions["target_0"])
    )
    ugv_term = erg.team_growth_need(d, sees_ugv, cfg.ugv.obs_range, cfg.ugv.best_distance)
    assert so["target_0"]["own_needs"][1] == pytest.approx(-(-1.0 + float(ugv_term)))
    assert so["target_0"]["own_needs"][1] != pytest.approx(po["target_0"]["own_needs"][1])
    paper.close()
    sensed.close()
    with pytest.raises(ValueError, match="target_needs"):
        make_env(target_needs="oracle")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("runs") / "run"
    cfg = apply_overrides(small(), {"total_env_steps": 80})
    t = Trainer(cfg, path)
    t.run(progress=False)
    t.close()
    return path


def test_fixed_needs_at_evaluation_time(run, capsys):
    from needsrl.experiments.evaluate import evaluate_run

    plain = evaluate_run(run, episodes=2, target="evasive")
    fixed = evaluate_run(run, episodes=2, target="evasive", fix_others="0.1,0.5,0.4")
    assert fixed["fix_others"] == pytest.approx([0.1, 0.5, 0.4]) and plain["fix_others"] is None
    both = evaluate_run(run, episodes=2, target="evasive", fix_own=(0.8, 0.1, 0.1))
    assert both["fix_own"] == pytest.approx([0.8, 0.1, 0.1])
    args = ["evaluate", str(run), "--episodes", "2", "--target", "evasive", "--actions", "mean"]
    assert main([*args, "--fix-own", "0.1,0.1,0.8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fix_own"] == pytest.approx([0.1, 0.1, 0.8])
    assert main([*args, "--fix-others", "0.5,0.5,0.5"]) == 2
    assert "fix_others" in capsys.readouterr().err


def test_fixed_needs_reach_the_decision_input(batch):
    from needsrl.agents.networks import FixedNeeds

    spaces, obs = batch
    fixed = FixedNeeds(own=torch.tensor([0.1, 0.1, 0.8]))
    agents = NeedsAgents(spaces, AgentConfig(), list(spaces), fixed={"uav_0": fixed})
    net = agents.networks["uav_0"]
    x = net.needs_inputs(torch.full((4, 3), 1 / 3), torch.full((4, 3), 0.2), fixed)
    assert torch.allclose(x[:, :3], torch.tensor([0.1, 0.1, 0.8]).expand(4, 3))
    assert torch.allclose(x[:, 3:], torch.full((4, 3), 0.2))


def test_evaluation_refuses_a_checkpoint_of_another_config(run, tmp_path):
    import shutil

    from needsrl.experiments.evaluate import evaluate_run

    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    cfg = yaml.safe_load((copy / "config.yaml").read_text())
    cfg["env"]["max_steps"] = 40
    (copy / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="differs in env.max_steps from .*config.yaml"):
        evaluate_run(copy, episodes=2, target="evasive")
    cfg["agent"] = cfg.pop("team_agent")  # a needsrl 0.1 run folder
    (copy / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="agent: split into team_agent"):
        evaluate_run(copy, episodes=2, target="evasive")


def test_render_plays_evaluation_episode_zero(run, tmp_path):
    from needsrl.experiments.evaluate import evaluate_run
    from needsrl.experiments.render_run import render_run

    for target in ("evasive", "self"):
        one = evaluate_run(run, episodes=1, target=target, num_envs=1)
        many = evaluate_run(run, episodes=3, target=target, num_envs=3)
        shown = render_run(run, tmp_path / target, target=target)
        assert shown["team_return"] == pytest.approx(one["team_return"], abs=1e-4)
        assert one["team_return"] == pytest.approx(
            evaluate_run(run, episodes=1, target=target, num_envs=3)["team_return"], abs=1e-4
        )
        assert many["episodes"] == 3
    assert (
        main(["render", "--run", str(run), "--out", str(tmp_path / "b"), "--checkpoint", "best"])
        == 2
    )
    (tmp_path / "file").write_text("x")
    assert main(["render", "--run", str(run), "--out", str(tmp_path / "file")]) == 2
    assert main(["render", "--out", str(tmp_path / "file")]) == 2  # scripted episodes
    assert main(["train", "--out", str(tmp_path / "file"), "--quiet"]) == 2


def test_render_shows_the_predictions_beside_the_shares_they_predict(run, tmp_path):
    import csv

    from needsrl.experiments.render_run import render_run

    shown = render_run(run, tmp_path, target="self")
    rows = list(csv.DictReader(open(shown["predictions_csv"])))
    needs = list(csv.DictReader(open(shown["needs_csv"])))
    steps = len(needs) // 3
    assert len(rows) == 3 * steps  # every robot of this run acts
    target_shares = [
        [float(r[f"share_{n}"]) for n in "ERG"] for r in needs if r["agent"] == "target_0"
    ]
    team = {a: [r for r in rows if r["agent"] == a] for a in ("uav_0", "ugv_0")}
    for a, series in team.items():
        # Decision t saw the state after step t (needs CSV step t): the target's true shares.
        for t in range(1, steps):
            truth = [float(series[t][f"true_{n}"]) for n in "ERG"]
            assert truth == pytest.approx(target_shares[t - 1], abs=1e-5), (a, t)
    for e in shown["prediction_errors"].values():
        assert set(e) == {"predicted", "aligned", "mean_truth"} and all(v >= 0 for v in e.values())
    assert Path(shown["predictions_plot"]).stat().st_size > 0


def test_a_negative_seed_is_refused_by_name(tmp_path):
    env = make_env()
    with pytest.raises(ValueError, match="seed: got -1"):
        env.reset(seed=-1)
    env.close()
    assert main(["render", "--out", str(tmp_path), "--seed", "-1"]) == 2
