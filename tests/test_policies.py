"""Scripted policies: their interface, and that each does what its name says.

The behaviour tests compare policies over 30 seeded episodes of the default 100 steps:
tracked fraction is the mean over episodes of ``infos[a]["tracked"]`` per step, success
the fraction of episodes tracked at every step (``infos[a]["success"]`` at the last step).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from needsrl import TARGET, TEAM, UAV, UGV, EnvConfig, make_env, make_vector_env
from needsrl.policies import (
    POLICIES,
    Evasive,
    Flee,
    GreedyPursuit,
    Hide,
    Intercept,
    LastSeen,
    RandomWalk,
    ToDestination,
    make_policy,
    reset_policy,
)

EPISODES = 30


@cache
def team_stats(target_policy: str, team: str, episodes: int = EPISODES) -> tuple[float, float]:
    """(tracked fraction, success rate) of a team against an env-driven target.

    ``team``: ``"greedy"`` (greedy_pursuit for both robots), ``"random"`` (uniform random
    actions) or ``"static"`` (zero actions).
    """
    env = make_env(target_policy=target_policy)
    pursuit = make_policy("greedy_pursuit")
    rng = np.random.default_rng(1234)
    fractions, successes = [], []
    for episode in range(episodes):
        env.reset(seed=episode)
        reset_policy(pursuit, np.random.default_rng(episode))
        tracked = []
        while env.agents:
            state = env.world_state()
            if team == "greedy":
                actions = {a: pursuit(state, a) for a in env.agents}
            elif team == "random":
                actions = {a: rng.uniform(-1, 1, 2) for a in env.agents}
            else:
                actions = {a: np.zeros(2) for a in env.agents}
            _, _, _, _, infos = env.step(actions)
            tracked.append(infos[UAV]["tracked"])
        fractions.append(np.mean(tracked))
        successes.append(infos[UAV]["success"])
        assert infos[UAV]["tracked_fraction"] == pytest.approx(fractions[-1])
    env.close()
    return float(np.mean(fractions)), float(np.mean(successes))


# --- behaviour -----------------------------------------------------------------------------
def test_greedy_team_tracks_random_walk_far_better_than_random_team():
    greedy_fraction, greedy_success = team_stats("random_walk", "greedy")
    random_fraction, random_success = team_stats("random_walk", "random")
    # The UAV's 10 m view lets even a random team keep the target in view ~90% of the time,
    # so the tracked fraction leaves little room; success (every step tracked) separates.
    assert greedy_fraction >= 0.95
    assert greedy_fraction >= random_fraction + 0.05
    assert greedy_success >= random_success + 0.2, (greedy_success, random_success)


def test_evasive_escapes_static_team_more_than_random_walk():
    evasive_fraction, evasive_success = team_stats("evasive", "static")
    walk_fraction, walk_success = team_stats("random_walk", "static")
    assert evasive_fraction <= walk_fraction - 0.3, (evasive_fraction, walk_fraction)
    assert evasive_success <= walk_success - 0.3, (evasive_success, walk_success)


def test_evasive_leaves_the_uav_view():
    """Against a static team the evasive target is out of the UAV's view at the end."""
    env = make_env(target_policy="evasive")
    escaped = 0
    for episode in range(10):
        env.reset(seed=100 + episode)
        while env.agents:
            _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
        s = env.world_state()
        d = np.hypot(*(s.positions[TARGET] - s.positions[UAV]))
        escaped += d > env.config.uav.obs_range and not infos[UAV]["tracked"]
    env.close()
    assert escaped >= 9


def test_to_destination_reduces_distance_to_destination():
    env = make_env(target_policy="to_destination")
    reductions = []
    for episode in range(10):
        env.reset(seed=episode)
        s = env.world_state()
        start = np.hypot(*(s.destination - s.positions[TARGET]))
        while env.agents:
            env.step({a: np.zeros(2) for a in env.agents})
        s = env.world_state()
        reductions.append(start - np.hypot(*(s.destination - s.positions[TARGET])))
    env.close()
    reductions = np.array(reductions)
    # At 2 m/s for 10 s the target covers at most 20 m; it goes around obstacles on the way.
    assert (reductions > 5.0).all(), reductions
    assert reductions.mean() > 15.0, reductions


def test_to_destination_goes_around_an_obstacle_in_the_way():
    ob = (0.0, 0.0, 4.0, 1.0)
    env = make_env(EnvConfig(layout=(ob,)), target_policy="to_destination")
    env.reset(seed=0)
    core = env.core
    # Target straight behind the obstacle from its destination: head-on, no lean to a side.
    positions = np.array([[-15.0, 15.0], [-15.0, -15.0], [-5.0, 0.0]])
    core.physics[0].build(core.layouts[0], positions, core.pad, rebuild=True)
    core.pos[0] = positions
    core.destination[0] = [8.0, 0.0]
    while env.agents:
        env.step({a: np.zeros(2) for a in env.agents})
    assert np.hypot(*(core.pos[0, 2] - [8.0, 0.0])) < 0.5
    env.close()


# --- the env drives the target -------------------------------------------------------------
def test_env_with_target_policy_drives_target():
    env = make_env(target_policy="evasive")
    assert env.possible_agents == [UAV, UGV]
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == {UAV, UGV}
    start = env.core.pos[0, 2].copy()
    for _ in range(10):
        obs, rewards, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    assert set(obs) == set(rewards) == {UAV, UGV}
    moved = np.hypot(*(env.core.pos[0, 2] - start))
    assert moved > 1.0, "the env moved the target"
    env.close()


def test_env_with_callable_target_policy():
    env = make_env(target_policy=lambda state, agent: np.array([1.0, 0.0]))
    env.reset(seed=0)
    start = env.core.pos[0, 2].copy()
    env.step({a: np.zeros(2) for a in env.agents})
    step = env.config.target.max_speed * env.config.decision_dt
    # Free motion unless the target starts right at an obstacle.
    assert env.core.pos[0, 2, 0] - start[0] == pytest.approx(step, abs=1e-3)
    env.close()


def test_env_rejects_unknown_target_policy():
    with pytest.raises(ValueError, match="random_walk"):
        make_env(target_policy="nope")


def test_target_policy_episodes_are_reproducible():
    runs = []
    for _ in range(2):
        env = make_env(target_policy="random_walk")
        env.reset(seed=7)
        for _ in range(30):
            env.step({a: np.zeros(2) for a in env.agents})
        runs.append(env.core.trails[0, :31].copy())
        env.close()
    np.testing.assert_array_equal(runs[0], runs[1])


class _Counter:
    """A stateful policy: +x for its first 5 calls of an episode, then -x."""

    def reset(self, rng: np.random.Generator) -> None:
        self.calls = 0

    def __call__(self, state, agent):
        self.calls += 1
        return np.array([1.0 if self.calls <= 5 else -1.0, 0.0], np.float32)


def _target_paths(target_policy, steps: int = 12) -> np.ndarray:
    """``[steps, 3, 2]`` target positions in a 3-world vector env against a static team."""
    env = make_vector_env(num_envs=3, target_policy=target_policy)
    env.reset(seed=5)
    path = []
    for _ in range(steps):
        env.step({a: np.zeros((3, 2)) for a in env.agents})
        path.append([env.world_state(b).positions[TARGET] for b in range(3)])
    env.close()
    return np.array(path)


@pytest.mark.parametrize("name", ["random_walk", "evasive"])
def test_policy_instance_plays_each_world_as_the_named_policy(name):
    """One instance (or a class) passed to a vector env is one policy per world."""
    np.testing.assert_array_equal(_target_paths(POLICIES[name]()), _target_paths(name))
    np.testing.assert_array_equal(_target_paths(POLICIES[name]), _target_paths(name))


def test_stateful_callable_gets_its_own_copy_per_world():
    env = make_vector_env(num_envs=3, target_policy=(policy := _Counter()))
    policies = env._core.policies
    assert policies[0] is policy and len({id(p) for p in policies}) == 3
    env.close()
    # Each world's target goes +x for 5 steps, then -x: as one unshared counter drives it.
    dx = np.diff(_target_paths(_Counter(), steps=10)[..., 0], axis=0)  # [9, worlds]
    assert (dx[:4] > 0).all() and (dx[5:] < 0).all(), dx


# --- interface -----------------------------------------------------------------------------
def test_make_policy_names_and_errors():
    assert set(POLICIES) == {
        "random_walk",
        "to_destination",
        "evasive",
        "greedy_pursuit",
        "intercept",
        "last_seen",
        "flee",
        "hide",
    }
    classes = {
        "random_walk": RandomWalk,
        "to_destination": ToDestination,
        "evasive": Evasive,
        "greedy_pursuit": GreedyPursuit,
        "intercept": Intercept,
        "last_seen": LastSeen,
        "flee": Flee,
        "hide": Hide,
    }
    for name, cls in classes.items():
        assert isinstance(make_policy(name), cls)
    assert make_policy("evasive") is not make_policy("evasive"), "a fresh policy per call"
    with pytest.raises(ValueError) as err:
        make_policy("nope")
    message = str(err.value)
    assert "'nope'" in message
    for name in POLICIES:
        assert name in message

    def f(state, agent):
        return np.zeros(2, np.float32)

    assert make_policy(f) is f and make_policy(f, fresh=True) is f, "functions are shared"
    reset_policy(f, np.random.default_rng(0))  # plain functions need no reset
    policy = Evasive(flee_weight=5.0)
    own = make_policy(policy, fresh=True)  # a deep copy: the caller's own state
    assert own is not policy and isinstance(own, Evasive) and own.flee_weight == 5.0
    assert make_policy(policy) is policy
    assert isinstance(make_policy(GreedyPursuit), GreedyPursuit), "a class is a factory"


@pytest.mark.parametrize(
    "name, agent",
    [
        ("evasive", UAV),
        ("evasive", UGV),
        ("to_destination", UAV),
        ("to_destination", UGV),
        ("greedy_pursuit", TARGET),
        ("intercept", TARGET),
        ("last_seen", TARGET),
        ("flee", UAV),
        ("hide", UGV),
    ],
)
def test_policy_rejects_robot_it_cannot_drive(name, agent):
    env = make_env()
    env.reset(seed=0)
    policy = make_policy(name)
    policy.reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match=agent):
        policy(env.world_state(), agent)
    env.close()


DRIVES = {
    "random_walk": (UAV, UGV, TARGET),
    "to_destination": (TARGET,),
    "evasive": (TARGET,),
    "greedy_pursuit": TEAM,
    "intercept": TEAM,
    "last_seen": TEAM,
    "flee": (TARGET,),
    "hide": (TARGET,),
}


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_policy_actions_are_float32_in_action_space(name):
    env = make_env()
    policy = make_policy(name)
    rng = np.random.default_rng(0)
    for episode in range(3):
        env.reset(seed=episode)
        policy.reset(np.random.default_rng(episode))
        for _ in range(30):
            state = env.world_state()
            actions = {a: rng.uniform(-1, 1, 2) for a in env.agents}
            for agent in DRIVES[name]:
                a = policy(state, agent)
                assert isinstance(a, np.ndarray) and a.dtype == np.float32 and a.shape == (2,)
                assert np.isfinite(a).all() and (np.abs(a) <= 1.0).all()
                assert env.action_space(agent).contains(a)
                actions[agent] = a
            env.step(actions)
    env.close()
