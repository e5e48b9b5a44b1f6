"""``last_seen``: the scripted team that knows only what each robot's observation holds,
and the sight it reads from the env's :class:`WorldState`."""

from __future__ import annotations

import numpy as np

from needsrl import UAV, UGV, make_env
from needsrl.policies import GreedyPursuit, LastSeen


def _placed(env, positions, headings=None):
    """Put the robots at ``positions [uav, ugv, target]`` and observe again."""
    core = env.core
    core.pos[0] = positions
    if headings is not None:
        core.heading[0] = headings
    core.observe()
    return env.world_state()


def test_world_state_holds_each_team_robot_s_sight_and_the_link():
    env = make_env(n_obstacles=0)
    env.reset(seed=0)
    state = env.world_state()  # the spawn puts the target in the UAV's view
    assert state.sees_target[UAV] and state.team_robot_knows_target(UGV) == state.comm_link
    # The target 12 m from the UAV (range 10 m), right ahead of the UGV (2 m, facing +x).
    state = _placed(env, [[-12.0, 0.0], [-1.0, 0.0], [0.0, 0.0]], [0.0, 0.0, 0.0])
    assert state.sees_target == {UAV: False, UGV: True} and state.comm_link
    assert state.team_robot_knows_target(UAV) and state.team_robot_knows_target(UGV)
    # The same, with the UAV beyond comm range (15 m): it no longer learns of the sighting.
    state = _placed(env, [[-17.0, 0.0], [-1.0, 0.0], [0.0, 0.0]], [0.0, 0.0, 0.0])
    assert not state.comm_link and not state.team_robot_knows_target(UAV)
    assert state.team_robot_knows_target(UGV)
    # The UGV facing away: nobody sees it.
    state = _placed(env, [[-12.0, 0.0], [-1.0, 0.0], [0.0, 0.0]], [0.0, np.pi, 0.0])
    assert state.sees_target == {UAV: False, UGV: False}
    env.close()


def test_last_seen_pursues_the_last_sighting_moved_on_by_its_velocity():
    env = make_env(n_obstacles=0)
    env.reset(seed=0)
    core = env.core
    policy = LastSeen()
    core.steps[0] = 5
    state = _placed(env, [[0.0, 0.0], [-6.0, 0.0], [6.0, 0.0]])
    assert state.sees_target[UAV]
    np.testing.assert_allclose(policy.goal(state, UAV), [6.0, 0.0])
    core.steps[0] = 7  # seen again two steps on, 0.4 m further: 2 m/s in +y
    state = _placed(env, [[0.0, 0.0], [-6.0, 0.0], [6.0, 0.4]])
    np.testing.assert_allclose(policy.goal(state, UAV), [6.0, 0.4])
    # Out of sight three steps later (12 m off, the UGV facing away), wherever it really
    # is: the sighting moved on 0.6 m.
    core.steps[0] = 10
    state = _placed(env, [[0.0, 0.0], [-6.0, 0.0], [-8.0, -9.0]], [0.0, np.pi, 0.0])
    assert not state.team_robot_knows_target(UAV)
    np.testing.assert_allclose(policy.goal(state, UAV), [6.0, 1.0])
    assert policy(state, UAV)[0] > 0 and GreedyPursuit()(state, UAV)[0] < 0, "privileged"
    # Long out of sight: the lead stops at max_lead seconds.
    core.steps[0] = 500
    state = _placed(env, [[0.0, 0.0], [-6.0, 0.0], [-8.0, -9.0]], [0.0, np.pi, 0.0])
    np.testing.assert_allclose(policy.goal(state, UAV), [6.0, 0.4 + 2.0 * policy.max_lead])
    policy.reset(np.random.default_rng(0))  # a new episode forgets the sightings
    np.testing.assert_allclose(policy.goal(state, UAV), state.positions[UAV])
    env.close()
