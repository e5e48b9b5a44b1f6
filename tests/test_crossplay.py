"""Cross-play: one run's team against another run's learned target, and the sweep matrix."""

from __future__ import annotations

import json

import pytest
from test_ppo import SMALL_ENV, train_small

from needsrl.configs import InputError, apply_overrides
from needsrl.experiments import crossplay
from needsrl.experiments.evaluate import evaluate_run


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    train_small(root / "a-s1", seed=1)
    train_small(root / "b-s2", seed=2)
    return root


def test_a_run_against_its_own_target_by_target_from_scores_as_its_own_evaluation(sweep):
    run = sweep / "a-s1"
    own = evaluate_run(run, episodes=2)
    cross = evaluate_run(run, episodes=2, target_from=run)
    for key in ("success_rate", "tracked_fraction", "team_return", "returns"):
        assert cross[key] == own[key], key
    other = evaluate_run(run, episodes=2, target_from=sweep / "b-s2")
    assert other["target_from"] == str(sweep / "b-s2")
    assert other["returns"]["target_0"] != own["returns"]["target_0"]  # another network


def test_cross_play_refuses_what_it_cannot_play(sweep, tmp_path):
    run = sweep / "a-s1"
    with pytest.raises(InputError, match="team self"):
        evaluate_run(run, episodes=1, target_from=run, team="greedy_pursuit")
    scripted = train_small(tmp_path / "scripted", target="evasive")
    with pytest.raises(InputError, match="no target network"):
        evaluate_run(run, episodes=1, target_from=scripted)
    oracle_env = apply_overrides(SMALL_ENV, {"target_knows_pursuers": True})
    oracle = train_small(tmp_path / "oracle", env=oracle_env)
    with pytest.raises(InputError, match="same shapes"):
        evaluate_run(run, episodes=1, target_from=oracle)


def test_the_matrix_fills_every_pair_caches_it_and_groups_by_variant(sweep, monkeypatch):
    rows = crossplay.crossplay_matrix(sweep, episodes=2, progress=False)
    assert [(r["team_run"], r["target_run"]) for r in rows] == [
        ("a-s1", "a-s1"),
        ("a-s1", "b-s2"),
        ("b-s2", "a-s1"),
        ("b-s2", "b-s2"),
    ]
    diagonal = evaluate_run(sweep / "b-s2", episodes=2)
    assert rows[3]["team_return"] == diagonal["team_return"]
    assert {r["team_variant"] for r in rows} == {"a", "b"}

    def no_evaluation(*args, **kwargs):
        raise AssertionError("a cached pair was evaluated again")

    monkeypatch.setattr(crossplay, "evaluate_run", no_evaluation)
    assert crossplay.crossplay_matrix(sweep, episodes=2, progress=False) == rows
    report = crossplay.run_crossplay(sweep, episodes=2, progress=False)
    assert "| a | b | 1 |" in report
    assert (sweep / "crossplay.png").stat().st_size > 0
    cache = json.loads((sweep / "crossplay.json").read_text())
    assert len(cache) == 4
    (sweep / "crossplay.json").write_text('{"a-s1 | a-s1": {"st')  # torn: scored again
    monkeypatch.setattr(crossplay, "evaluate_run", evaluate_run)
    assert crossplay.crossplay_matrix(sweep, episodes=2, progress=False) == rows
    cache["a-s1 | b-s2"] = "not a pair"  # a foreign entry: that pair is scored again
    (sweep / "crossplay.json").write_text(json.dumps(cache))
    assert crossplay.crossplay_matrix(sweep, episodes=2, progress=False) == rows
    assert len(json.loads((sweep / "crossplay.json").read_text())) == 4


def test_a_folder_without_runs_is_refused(tmp_path):
    with pytest.raises(InputError, match="no run folders"):
        crossplay.sweep_runs(tmp_path)
    with pytest.raises(InputError, match="not a folder"):
        crossplay.sweep_runs(tmp_path / "missing")


def test_a_cells_interval_is_over_team_runs_not_seed_pairs():
    # Two team runs x three target runs of one variant pair: six pairs that share runs.
    rows = [
        {"team_variant": "a", "target_variant": "b", "team_run": t, "team_return": v}
        for t, vs in (("a-s0", (1.0, 2.0, 3.0)), ("a-s1", (5.0, 6.0, 7.0)))
        for v in vs
    ]
    assert crossplay._grouped(rows, "team_return") == {("a", "b"): [2.0, 6.0]}
    report = crossplay.crossplay_report(
        [{**r, "success_rate": 1.0, "tracked_fraction": 1.0} for r in rows], episodes=1
    )
    assert "| a | b | 2 |" in report  # two team runs, not six pairs


def test_a_prepared_evaluation_plays_the_episodes_of_evaluate_run(sweep):
    from needsrl.env.vector import VectorTrackingEnv
    from needsrl.experiments.episodes import play_episodes
    from needsrl.experiments.evaluate import EVAL_SEED, prepare_evaluation

    run = sweep / "a-s1"
    cases = (
        {"target": "evasive"},
        {"team": "greedy_pursuit"},
        {"target_from": run},
        {"fix_own": "1,0,0", "fix_others": "0,0.5,0.5"},
    )
    for kwargs in cases:
        plan = prepare_evaluation(run, **kwargs)
        env = VectorTrackingEnv(plan.env_cfg, 2, target_policy=plan.scripted, autoreset=False)
        steps: list[int] = []
        hook = steps.append  # a script's own hook sees every step of the same episodes
        try:
            log = play_episodes(env, 2, plan.actor, EVAL_SEED, on_step=lambda *a, f=hook: f(1))
        finally:
            env.close()
        want = evaluate_run(run, episodes=2, **kwargs)
        assert log.summary()["returns"] == want["returns"], kwargs
        assert want["target"] == plan.target_label
        assert len(steps) == SMALL_ENV.max_steps  # 2 worlds side by side, an episode each
    shares = prepare_evaluation(run, **cases[-1]).fixed
    assert shares.own.tolist() == [1.0, 0.0, 0.0] and shares.others.tolist() == [0.0, 0.5, 0.5]
    with pytest.raises(InputError, match="team: got 'nobody'"):
        prepare_evaluation(run, team="nobody")
