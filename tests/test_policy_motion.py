"""Scripted policies' motion, one decision at a time in an open arena (full per-axis
speed, where pursuit slows and stops, interception's lead and flight from the UGV), and a
policy instance played as a team (a copy per world, scored as its name)."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl import TARGET, UAV, UGV, EnvConfig, make_env
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import ScriptedTeam
from needsrl.policies import Flee, GreedyPursuit, Intercept, make_policy
from needsrl.policies.planning import full_speed


# --- speed: the action box is per axis -----------------------------------------------------
def _open_world(positions, destination=(15.0, 15.0)):
    """An env on an open arena with the robots placed at ``positions [uav, ugv, target]``."""
    env = make_env(n_obstacles=0)
    env.reset(seed=0)
    core = env.core
    positions = np.asarray(positions, dtype=np.float64)
    core.physics[0].build(core.layouts[0], positions, core.pad, rebuild=True)
    core.pos[0], core.destination[0] = positions, destination
    return env


@pytest.mark.parametrize(
    "name, agent, positions",
    [  # far from the walls, the goal (target or destination) diagonally ahead
        ("greedy_pursuit", UAV, [[-10.0, -10.0], [-15.0, 10.0], [10.0, 10.0]]),
        ("evasive", TARGET, [[-3.0, -3.0], [15.0, -15.0], [0.0, 0.0]]),  # the UAV behind
        ("to_destination", TARGET, [[-3.0, -3.0], [15.0, -15.0], [0.0, 0.0]]),
    ],
)
def test_scripts_run_diagonally_at_full_per_axis_speed(name, agent, positions):
    env = _open_world(positions)
    policy = make_policy(name)
    policy.reset(np.random.default_rng(0))
    a = policy(env.world_state(), agent)
    assert np.abs(a).max() == 1.0 and a == pytest.approx([1.0, 1.0])
    i = env.possible_agents.index(agent)
    start = env.core.pos[0, i].copy()
    env.step({b: a if b == agent else np.zeros(2) for b in env.agents})
    step = np.sqrt(2) * env.config.robot(agent).max_speed * env.config.decision_dt
    assert np.hypot(*(env.core.pos[0, i] - start)) == pytest.approx(step, abs=1e-3)
    env.close()


def test_greedy_pursuit_slows_to_d_star_in_the_same_scale():
    env = _open_world([[0.0, 0.0], [-15.0, 10.0], [2.5, 2.5]])
    policy = GreedyPursuit()
    # d - d* = 1.54 m, beyond the 1 m slow-down ramp: full speed; then 0.55 m: that fraction.
    assert policy(env.world_state(), UAV) == pytest.approx([1.0, 1.0])
    env.core.pos[0, 2] = [1.8, 1.8]
    fraction = np.hypot(1.8, 1.8) - env.config.uav.best_distance
    assert policy(env.world_state(), UAV) == pytest.approx([fraction, fraction])
    env.close()


def test_greedy_pursuit_stops_where_told_and_refuses_bad_stops():
    # The target 2.55 m from the UAV, 1.8 m from the UGV (both within their slow-down ramps).
    env = _open_world([[0.0, 0.0], [0.0, 1.8], [1.8, 1.8]])
    d = np.hypot(1.8, 1.8)
    state = env.world_state()
    # d* = 2 m: 0.55 of full speed; told 1 m: full speed; told 3 m: backing off.
    assert GreedyPursuit()(state, UAV) == pytest.approx([d - 2.0] * 2)
    assert GreedyPursuit(stop={UAV: 1.0})(state, UAV) == pytest.approx([1.0, 1.0])
    assert GreedyPursuit(stop={UAV: 3.0})(state, UAV) == pytest.approx([d - 3.0] * 2)
    # The UGV, not named, keeps its own d* of 1.2 m: 0.6 of full speed; told 0.5 m: full.
    assert GreedyPursuit(stop={UAV: 0.0})(state, UGV) == pytest.approx([1.8 - 1.2, 0.0])
    assert GreedyPursuit(stop={UGV: 0.5})(state, UGV) == pytest.approx([1.0, 0.0])
    env.close()
    bad_stops = [{UAV: -1.0}, {"target_0": 1.0}, {UAV: float("nan")}, {UAV: float("inf")}]
    for bad in [*bad_stops, {UAV: "1"}, {UAV: True}, 1.5, [(UAV, 1.0)]]:
        with pytest.raises(InputError, match="stop: got"):
            GreedyPursuit(stop=bad)


def test_a_scripted_team_of_a_policy_instance_gives_each_world_its_own_copy():
    env = VectorTrackingEnv(EnvConfig(n_obstacles=9), 3, target_policy="evasive", autoreset=False)
    policy = GreedyPursuit(stop={UAV: 1.0})
    team = ScriptedTeam(policy)
    team.reset(env, 0)
    copies = {id(p) for p in team.policies.values()}
    assert len(copies) == 6 and id(policy) not in copies
    assert all(p.stop == {UAV: 1.0} for p in team.policies.values())
    env.close()


def test_a_policy_instance_scores_as_its_name_on_the_evaluation_worlds():
    from needsrl.experiments.evaluate import evaluate_scripted

    config = EnvConfig(n_obstacles=9, max_steps=20)
    named = evaluate_scripted("greedy_pursuit", "evasive", 3, config)
    instance = evaluate_scripted(GreedyPursuit(), "evasive", 3, config)
    assert instance == named and named["team"] == "greedy_pursuit"
    closer = evaluate_scripted(GreedyPursuit(stop={UAV: 0.0}), "evasive", 3, config)
    assert closer["returns"] != named["returns"]


def test_intercept_leads_a_moving_target_and_matches_greedy_on_a_still_one():
    env = make_env(n_obstacles=0)
    env.reset(seed=0)
    core = env.core
    core.pos[0] = [[0.0, 0.0], [-6.0, 0.0], [6.0, 0.0]]
    state = env.world_state()
    greedy, intercept = GreedyPursuit(), Intercept()
    np.testing.assert_allclose(intercept(state, UAV), greedy(state, UAV))  # target still
    core.last_action[0, 2] = [0.0, 1.0]  # the target runs +y at 2 m/s
    moving = env.world_state()
    lead = min(6.0 / moving.config.uav.max_speed, intercept.max_lead)  # 1.71 s, capped
    np.testing.assert_allclose(intercept.goal(moving, UAV), [6.0, 2.0 * lead])
    assert intercept(moving, UAV)[1] > 0.3 and abs(greedy(moving, UAV)[1]) < 1e-6
    env.close()


def test_flee_runs_directly_away_from_the_ugv_in_the_open():
    env = make_env(n_obstacles=0)
    env.reset(seed=0)
    env.core.pos[0] = [[0.0, 0.0], [-2.0, 0.0], [1.0, 1.0]]
    action = Flee()(env.world_state(), TARGET)
    np.testing.assert_allclose(action, full_speed(np.array([3.0, 1.0])), atol=1e-6)
    env.close()
