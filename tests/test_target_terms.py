"""The split of the target's Eq. 7 return into its four terms (``bench target-terms``)."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl import EnvConfig
from needsrl.bench.target_terms import episode_terms
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import ScriptedTeam, play_episodes
from needsrl.experiments.evaluate import EVAL_SEED
from needsrl.world.config import TARGET, TEAM


@pytest.mark.parametrize("zero_sum", ["total", "tracking", "none"])
def test_the_terms_add_up_to_the_targets_return_and_the_team_term_to_the_teams(zero_sum):
    config = EnvConfig(max_steps=12, n_obstacles=9, target_zero_sum=zero_sum)
    env = VectorTrackingEnv(config, 2, target_policy="evasive", autoreset=False)
    terms = episode_terms(env, ScriptedTeam("greedy_pursuit"), 3)  # two batches, the last cut
    assert terms.shape == (3, 9)
    target, team = np.zeros(env.num_envs), np.zeros(env.num_envs)
    per_episode: list[tuple[float, float]] = []

    def on_step(e, rewards, infos):
        for b in range(e.num_envs):
            robots = e.robot_needs(b)
            target[b] += robots[TARGET]["reward"]
            team[b] += sum(robots[a]["reward"] for a in TEAM)
        if on_step.steps == config.max_steps - 1:
            per_episode.extend(zip(target.tolist(), team.tolist(), strict=True))
            target[:], team[:] = 0.0, 0.0
        on_step.steps = (on_step.steps + 1) % config.max_steps

    on_step.steps = 0
    log = play_episodes(env, 3, ScriptedTeam("greedy_pursuit"), EVAL_SEED, on_step=on_step)
    env.close()
    expected = np.array(per_episode[:3])
    np.testing.assert_allclose(terms[:, :4].sum(1), expected[:, 0], atol=1e-9)  # Eq. 7
    if zero_sum == "total":  # the first term is the negated team return
        np.testing.assert_allclose(-terms[:, 0], expected[:, 1], atol=1e-9)
        np.testing.assert_allclose(-terms[:, 0], np.sum([log.returns[a] for a in TEAM], 0))
    elif zero_sum == "tracking":  # only the team's growth terms: not its whole return
        assert np.all(np.abs(-terms[:, 0] - expected[:, 1]) > 1e-6)
    else:
        np.testing.assert_array_equal(terms[:, 0], 0.0)
    assert np.any(terms[:, 1:4] != 0)
    assert np.all((terms[:, 4:7] >= 0) & (terms[:, 4:7] <= 1))  # fractions of the steps
    assert np.all(terms[:, 5] <= terms[:, 4])  # beside the UGV is near a hazard


def test_a_constant_target_has_no_action_spread_and_sits_at_the_boxs_edge():
    env = VectorTrackingEnv(
        EnvConfig(max_steps=12, n_obstacles=9),
        2,
        target_policy=lambda s, a: np.ones(2),
        autoreset=False,
    )
    terms = episode_terms(env, ScriptedTeam("greedy_pursuit"), 2)
    env.close()
    np.testing.assert_allclose(terms[:, 6], 1.0)
    np.testing.assert_allclose(terms[:, 7], 0.0, atol=1e-12)
    np.testing.assert_allclose(terms[:, 8], 0.0, atol=1e-12)  # tanh's slope at +-1


def test_the_tanh_slope_is_one_minus_the_squared_mean_action():
    env = VectorTrackingEnv(
        EnvConfig(max_steps=12, n_obstacles=9),
        2,
        target_policy=lambda s, a: np.array([0.5, 0.0]),
        autoreset=False,
    )
    terms = episode_terms(env, ScriptedTeam("greedy_pursuit"), 2)
    env.close()
    np.testing.assert_allclose(terms[:, 8], (0.75 + 1.0) / 2)


def test_against_the_runs_own_team_every_scripted_target_meets_that_team(tmp_path):
    import pytest

    from needsrl.bench.target_terms import SCRIPTED_TARGETS, run_target_terms
    from needsrl.configs import InputError
    from needsrl.training.config import TrainConfig
    from needsrl.training.trainer import Trainer

    env = EnvConfig(max_steps=20, n_obstacles=9)
    cfg = TrainConfig(
        env=env, num_envs=2, rollout_steps=20, seq_len=10, minibatches=2, epochs=1,
        total_env_steps=40, select_every=0,
    )  # fmt: skip
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.run(progress=False)
    trainer.close()
    report = run_target_terms([tmp_path / "run"], episodes=2, team="self")
    rows = [line for line in report.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 2 + len(SCRIPTED_TARGETS)  # the header, the run, each script
    assert "each run's own learned team" in report
    assert all(f"`{t}` (scripted) vs run's team" in report for t in SCRIPTED_TARGETS)
    greedy = run_target_terms([tmp_path / "run"], episodes=2, team="greedy_pursuit")
    learned_row = [line for line in greedy.splitlines() if line.startswith("| run (")]
    assert learned_row and learned_row[0] not in report  # another team played the target
    with pytest.raises(InputError, match="--team: got 'nobody'"):
        run_target_terms([tmp_path / "run"], episodes=2, team="nobody")


def test_a_run_trained_on_another_reward_can_be_scored_by_the_papers_eq7():
    import dataclasses

    from needsrl.bench.target_terms import run_target_terms
    from needsrl.configs import InputError

    paper = EnvConfig(max_steps=12, n_obstacles=9)
    target = dataclasses.replace(paper.target, need_weights=(1.0, 0.001, 1.0))
    rung = dataclasses.replace(paper, target_zero_sum="none", target=target)

    def terms(config, scoring=None):
        env = VectorTrackingEnv(config, 2, target_policy="evasive", autoreset=False)
        try:
            return episode_terms(env, ScriptedTeam("greedy_pursuit"), 2, scoring)
        finally:
            env.close()

    own = terms(rung)
    np.testing.assert_array_equal(own[:, 0], 0.0)  # no zero-sum term in its own reward
    # The same episodes (the scripts read the world, not the reward), scored as in `paper`.
    np.testing.assert_allclose(terms(rung, scoring=paper), terms(paper), atol=1e-9)
    with pytest.raises(InputError, match="--reward"):
        run_target_terms([], reward="eq7")
