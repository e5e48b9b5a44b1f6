"""The evasion bound: open-loop replays of target sequences against a scripted team."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl.bench.evasion_bound import (
    SCRIPTS,
    _episode_env,
    play_sequences,
    record_script,
    search_episode,
)
from needsrl.cli.main import main
from needsrl.configs import InputError
from needsrl.experiments.evaluate import EVAL_SEED, evaluate_scripted
from needsrl.world.config import EnvConfig

SHORT = EnvConfig(max_steps=25)


@pytest.mark.parametrize("target", ["evasive", "random_walk"])
def test_a_recorded_script_replayed_open_loop_scores_what_it_scored_closed_loop(target):
    # The world and the scripted team are deterministic, so the episode is a function of the
    # target's actions: this is what makes the search's bound a bound.
    seed = EVAL_SEED + 3
    seq = record_script(SHORT, seed, "greedy_pursuit", target)
    assert seq.shape == (25, 2) and np.abs(seq).max() <= 1.0
    closed = evaluate_scripted("greedy_pursuit", target, 1, SHORT, seed=seed)
    env, start = _episode_env(SHORT, 2, seed)
    try:
        # Two worlds, the same sequence: the same return, and again when replayed.
        first = play_sequences(env, start, "greedy_pursuit", np.stack([seq, seq]))
        again = play_sequences(env, start, "greedy_pursuit", np.stack([seq, seq]))
    finally:
        env.close()
    np.testing.assert_allclose(first.team_return, closed["team_return"], rtol=1e-9)
    np.testing.assert_array_equal(first.team_return, again.team_return)
    assert first.success[0] == bool(closed["success_rate"])


def test_the_search_never_ends_above_the_best_script_and_its_sequence_replays():
    seed = EVAL_SEED + 1
    found = search_episode(SHORT, seed, population=6, iterations=2, hold=5)
    assert set(found.scripts) == set(SCRIPTS)
    assert found.bound.team_return[0] <= min(found.scripts.values()) + 1e-9
    assert found.sequence.shape == (25, 2) and np.abs(found.sequence).max() <= 1.0
    env, start = _episode_env(SHORT, 1, seed)
    try:
        replay = play_sequences(env, start, "greedy_pursuit", found.sequence[None])
    finally:
        env.close()
    np.testing.assert_allclose(replay.team_return, found.bound.team_return)
    again = search_episode(SHORT, seed, population=6, iterations=2, hold=5)
    np.testing.assert_array_equal(again.sequence, found.sequence)  # seeded
    for robot, steps in found.bound.contact_steps.items():
        assert 0 <= steps[0] <= 25, robot
    clear = search_episode(SHORT, seed, population=6, iterations=2, hold=5, contact_free=True)
    assert clear.bound.contact_steps["target_0"][0] <= found.bound.contact_steps["target_0"][0]
    assert clear.bound.team_return[0] >= found.bound.team_return[0] - 1e-9 or (
        clear.bound.contact_steps["target_0"][0] < found.bound.contact_steps["target_0"][0]
    )


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"team": "evasive"}, "team"),
        ({"population": 3}, "population"),
        ({"iterations": 0}, "iterations"),
        ({"hold": 0}, "hold"),
        ({"elite": 1.0}, "elite"),
    ],
)
def test_bad_search_settings_are_refused_by_name(kwargs, field):
    with pytest.raises(InputError, match=field):
        search_episode(SHORT, EVAL_SEED, **kwargs)


def test_a_sequence_of_the_wrong_shape_is_refused():
    env, start = _episode_env(SHORT, 2, EVAL_SEED)
    try:
        with pytest.raises(InputError, match="sequences"):
            play_sequences(env, start, "greedy_pursuit", np.zeros((2, 10, 2)))
    finally:
        env.close()


def test_the_cli_refuses_an_unknown_scenario(capsys):
    assert main(["bench", "evasion-bound", "--scenario", "moon", "--episodes", "1"]) != 0
    assert "scenario" in capsys.readouterr().err
