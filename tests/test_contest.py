"""The contest: sparring worlds for the target, scores of the target, unseen worlds."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_ppo import small

from needsrl.cli.main import main
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import JointActor, NetworkActor, ScriptedTeam
from needsrl.experiments.evaluate import evaluate_run, load_agents, load_run
from needsrl.training.config import TrainConfig
from needsrl.training.sparring import SCRIPTED_TARGET, SCRIPTED_TEAM, SELF_PLAY
from needsrl.training.trainer import Trainer

TEAM = ("uav_0", "ugv_0")


def test_world_kinds_and_the_columns_each_side_learns_from(tmp_path):
    # 8 worlds: round(0.25 * 8) = 2 scripted-target worlds, round(0.25 * 8) = 2 scripted-team.
    cfg = small(num_envs=8, sparring_fraction=0.25, target_sparring_fraction=0.25)
    t = Trainer(cfg, tmp_path)
    assert t.worlds.kinds.tolist() == [SELF_PLAY] * 4 + [SCRIPTED_TEAM] * 2 + [SCRIPTED_TARGET] * 2
    assert t.buffers["uav_0"].rewards.shape[1] == 6  # self-play and the scripted target's
    assert t.buffers["target_0"].rewards.shape[1] == 6  # self-play and the scripted team's
    sent, scripted = [], []
    real_step = t.env.step
    for b, policies in t.worlds.scripted:
        for a, policy in policies.items():

            def recording(state, agent, policy=policy, b=b):
                out = policy(state, agent)
                scripted.append((len(sent), b, agent, out.copy()))
                return out

            policies[a] = recording

    def recording_step(actions):
        sent.append({a: np.array(v) for a, v in actions.items()})
        return real_step(actions)

    t.env.step = recording_step
    stats = t.collect()
    t.close()
    assert {b for _, b, a, _ in scripted if a in TEAM} == {4, 5}
    assert {b for _, b, a, _ in scripted if a == "target_0"} == {6, 7}
    for step, b, a, action in scripted:  # the env got the scripted side's action
        np.testing.assert_array_equal(sent[step][a][b], action)
    for suffix in ("", "_scripted_team", "_sparring"):
        assert 0.0 <= stats[f"charts/success_rate{suffix}"] <= 1.0
        assert np.isfinite(stats[f"charts/return_target_0{suffix}"])
    assert stats["charts/episodes_scripted_team"] == 2 * 2  # 2 worlds, 2 episodes each


def test_the_target_spars_with_intercept_and_is_scored_by_greedy_pursuit():
    cfg = TrainConfig(target_sparring_fraction=0.25)
    assert TrainConfig().target_sparring_worlds == 0  # off by default (BENCHMARKS.md)
    assert (cfg.sparring_worlds, cfg.target_sparring_worlds) == (8, 8)
    assert TrainConfig(target="evasive", target_sparring_fraction=0.25).target_sparring_worlds == 0
    assert TrainConfig(num_envs=1, target_sparring_fraction=0.25).target_sparring_worlds == 0
    both = TrainConfig(num_envs=2, sparring_fraction=0.5, target_sparring_fraction=0.5)
    assert (both.sparring_worlds, both.target_sparring_worlds) == (1, 1)  # no self-play
    # Scored by greedy_pursuit (evaluate --team, bench contest), trained against another.
    assert cfg.target_sparring_policy == "intercept"


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"target_sparring_fraction": 1.0}, "target_sparring_fraction"),
        ({"sparring_fraction": 0.6, "target_sparring_fraction": 0.5}, "target_sparring_fraction"),
        ({"target_sparring_policy": "evasive"}, "target_sparring_policy"),
    ],
)
def test_bad_sparring_settings_are_refused_by_name(fields, field):
    with pytest.raises(InputError, match=field):
        TrainConfig(**fields)


def test_a_run_with_both_kinds_of_sparring_is_deterministic(tmp_path):
    cfg = small(num_envs=4, sparring_fraction=0.25, target_sparring_fraction=0.25)
    runs = []
    for k in range(2):
        t = Trainer(cfg, tmp_path / str(k))
        runs.append(t.train_update())
        t.close()
    keys = [k for k in runs[0] if k.startswith(("charts/return", "losses/"))]
    assert any("scripted_team" in k for k in keys)
    assert {k: runs[0][k] for k in keys} == {k: runs[1][k] for k in keys}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    t = Trainer(small(num_envs=2), out)
    t.run(progress=False)
    t.close()
    return out


def test_joint_actor_takes_each_agent_from_its_own_actor(tiny_run):
    cfg, ckpt = load_run(tiny_run)
    env = VectorTrackingEnv(cfg.env, 2, autoreset=False)
    obs, _ = env.reset(seed=5)
    target_net = NetworkActor(load_agents(cfg, ckpt, ["target_0"], tiny_run))
    joint = JointActor(ScriptedTeam("greedy_pursuit"), target_net)
    joint.reset(env, 5)
    got = joint(obs)
    alone_team, alone_target = (
        ScriptedTeam("greedy_pursuit"),
        NetworkActor(load_agents(cfg, ckpt, ["target_0"], tiny_run)),
    )
    alone_team.reset(env, 5)
    alone_target.reset(env, 5)
    want = {**alone_team(obs), **alone_target(obs)}
    env.close()
    assert sorted(got) == ["target_0", "uav_0", "ugv_0"]
    for a in got:
        np.testing.assert_allclose(got[a], want[a])
    assert not np.allclose(got["uav_0"], 0)  # greedy pursuit moves


def test_the_trained_target_is_scored_against_a_scripted_team(tiny_run):
    greedy = evaluate_run(tiny_run, episodes=2, num_envs=2, team="greedy_pursuit")
    static = evaluate_run(tiny_run, episodes=2, num_envs=2, team="static")
    assert greedy["team"] == "greedy_pursuit"
    assert greedy["target"] == "self (trained target)"
    assert "target_0" in greedy["returns"]
    # The same target network against two teams: the team's side really changed.
    assert greedy["team_return"] != pytest.approx(static["team_return"])
    for result in (greedy, static):  # the team's return, split by need (Eq. 6)
        terms = result["team_terms"]
        assert list(terms) == ["existence", "relatedness", "growth"]
        assert sum(terms.values()) == pytest.approx(result["team_return"], abs=1e-6)
    assert greedy["team_terms"]["growth"] != pytest.approx(static["team_terms"]["growth"])
    with pytest.raises(InputError, match="team: a scripted team"):
        evaluate_run(tiny_run, episodes=1, team="greedy_pursuit", target="evasive")
    with pytest.raises(InputError, match="team: got 'evasive'"):
        evaluate_run(tiny_run, episodes=1, team="evasive")


def test_env_overrides_change_the_world_for_the_evaluation_only(tiny_run, monkeypatch):
    import needsrl.experiments.evaluate as ev

    built = []
    real = ev.VectorTrackingEnv

    def recording(config, *args, **kwargs):
        built.append(config)
        return real(config, *args, **kwargs)

    monkeypatch.setattr(ev, "VectorTrackingEnv", recording)
    result = evaluate_run(tiny_run, episodes=1, env_overrides={"n_obstacles": 4, "arena_size": 30})
    assert (built[-1].n_obstacles, built[-1].arena_size) == (4, 30.0)
    assert result["env_overrides"] == {"n_obstacles": 4, "arena_size": 30}
    assert load_run(tiny_run)[0].env.n_obstacles == 9  # the run itself is unchanged
    with pytest.raises(InputError, match="changes uav_0's observation 'map'"):
        evaluate_run(tiny_run, episodes=1, env_overrides={"uav.obs_range": 12.0})
    with pytest.raises(InputError, match="--env n_obstacle: unknown field"):
        evaluate_run(tiny_run, episodes=1, env_overrides={"n_obstacle": 4})


def test_cli_scores_scripted_pairs_and_runs_on_other_worlds(tiny_run, capsys):
    assert (
        main(
            [
                "evaluate",
                "--team",
                "greedy_pursuit",
                "--target",
                "evasive",
                "--episodes",
                "2",
                "--env",
                "n_obstacles=4",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "team greedy_pursuit vs target evasive" in out and "n_obstacles=4" in out
    assert main(["evaluate", str(tiny_run), "--episodes", "1", "--team", "greedy_pursuit"]) == 0
    assert "team greedy_pursuit vs target self (trained target)" in capsys.readouterr().out
    assert main(["evaluate", "--episodes", "1"]) == 2
    assert "run: required" in capsys.readouterr().err
    torch.set_num_threads(torch.get_num_threads())  # the CLI leaves the thread count as it was


def test_bench_contest_scores_every_match_on_every_layout_family(tiny_run, tmp_path):
    from needsrl.bench.contest_bench import LAYOUT_FAMILIES, contest_results, run_contest_bench
    from needsrl.experiments.episodes import NEED_TERMS
    from needsrl.experiments.records import archive_run

    rows = contest_results(tiny_run, episodes=1)
    matches = {(r["match"], r["layouts"]) for r in rows}
    assert ("team vs evasive", "training layouts") in matches
    assert ("team vs to_destination", "training layouts") in matches
    assert ("team vs hide", "training layouts") in matches  # the held-out target
    for family in LAYOUT_FAMILIES:
        assert ("team vs evasive", family) in matches
    assert ("greedy_pursuit vs its target", "training layouts") in matches
    assert all(np.isfinite(r["team_return"]) and 0 <= r["success"] <= 1 for r in rows)
    for r in rows:  # the split by need adds up to the team return, on both sides
        assert sum(r["terms"].values()) == pytest.approx(r["team_return"])
        assert sum(r["scripted_terms"].values()) == pytest.approx(r["scripted_return"])
    linked = tiny_run.parent / "renamed-s4"  # scored under one name, reported under another
    linked.symlink_to(tiny_run)
    again = contest_results(linked, episodes=1)  # from the cache
    assert {(r["run"], r["group"]) for r in again} == {("renamed-s4", "renamed")}
    assert [r["team_return"] for r in again] == [r["team_return"] for r in rows]
    # A record keeps the scores: scored again from it without the networks, under its name;
    # a match it was not scored on (another episode count) needs them, and says so.
    archive_run(tiny_run, tmp_path / "record-s0")
    kept = contest_results(tmp_path / "record-s0", episodes=1)
    assert [r["team_return"] for r in kept] == [r["team_return"] for r in rows]
    assert {r["group"] for r in kept} == {"record"}
    with pytest.raises(InputError, match="a run record .* keeps no networks"):
        contest_results(tmp_path / "record-s0", episodes=2)
    table = run_contest_bench([tmp_path / "record-s0"], episodes=1)
    evasive = next(r for r in rows if r["match"] == "team vs evasive")
    by_need = " / ".join(f"{evasive['terms'][k]:.1f}" for k in NEED_TERMS)
    assert f"| {evasive['team_return']:.1f} | {by_need} |" in table
    # Two sweeps' runs of one name are two groups, labelled by folder, compared by Welch.
    for folder in ("sweep_a", "sweep_b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "base-s0").symlink_to(tmp_path / "record-s0")
    both = run_contest_bench([tmp_path / "sweep_a/base-s0", tmp_path / "sweep_b/base-s0"], 1)
    assert "| sweep_a/base-s0 | team vs evasive | training layouts |" in both
    assert "\nsweep_b/base-s0: " in both  # the footer, under the same label
    assert "Each group minus sweep_a/base (the first given)" in both
    assert "| sweep_b/base | team vs evasive | training layouts | 0.00 | - | 0.0 | - |" in both


def test_intervals_over_seeds_are_students_t():
    from needsrl.experiments.stats import RATE, mean_interval

    text = mean_interval([1.0, 2.0, 3.0, 10.0])
    mean, low, high = (
        float(x) for x in text.replace("[", "").replace("]", "").replace(",", "").split()
    )
    # Student's t at 3 degrees of freedom: 4 +- 3.182 * 4.083 / 2, wider than the sample's
    # range, which a percentile bootstrap can never leave.
    assert (
        mean == 4.0
        and low == pytest.approx(-2.50, abs=0.01)
        and high == pytest.approx(10.50, abs=0.01)
    )
    assert mean_interval([5.0]) == "5.00"
    assert mean_interval([2.0, 2.0]) == "2.00 [2.00, 2.00]"
    # A rate's interval stops at the rate's range; its mean and the other end do not move.
    rates = [1.0, 1.0, 0.8]
    assert mean_interval(rates) == "0.93 [0.65, 1.22]"
    assert mean_interval(rates, bounds=RATE) == "0.93 [0.65, 1.00]"


def test_the_privileged_target_reads_the_pursuers_offsets():
    from pettingzoo.test import parallel_api_test

    import needsrl

    env = needsrl.make_env(target_knows_pursuers=True)
    obs, _ = env.reset(seed=3)
    plain = needsrl.make_env()
    plain_obs, _ = plain.reset(seed=3)
    vec = obs["target_0"]["vector"]
    assert env.observation_space("target_0")["vector"].shape == (14,)
    np.testing.assert_array_equal(vec[:10], plain_obs["target_0"]["vector"])
    s = env.unwrapped.world_state() if hasattr(env, "unwrapped") else env.world_state()
    t = s.positions["target_0"]
    want = np.concatenate([s.positions["uav_0"] - t, s.positions["ugv_0"] - t]) / 15.0
    np.testing.assert_allclose(vec[10:], np.clip(want, -1, 1), atol=1e-6)
    for _ in range(30):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert env.observation_space("target_0").contains(obs["target_0"])
    env.close()
    plain.close()
    parallel_api_test(needsrl.make_env(target_knows_pursuers=True), num_cycles=20)
