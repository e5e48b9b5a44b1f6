"""Scripted policies for any robot, all behind one interface.

A policy is a callable ``policy(state, agent) -> action`` with ``action`` a float32 ``(2,)``
in ``[-1, 1]`` (the env's action space), plus ``reset(rng)`` called at each episode start.
Scripted policies read the privileged :class:`WorldState`; they are baselines and opponents,
not observers. Any plain function ``f(state, agent)`` can stand in for one. The team's
pursuers are in :mod:`needsrl.policies.pursuit`, ``hide`` in :mod:`needsrl.policies.cover`,
the other scripts here, and every name in :data:`POLICIES`.

The action is scaled per axis by the robot's ``max_speed`` (Table 1 gives per-axis limits),
so a diagonal move can reach ``sqrt(2) * max_speed``; the scripts use that: full speed in a
direction ``u`` is the action ``u / max(|u_x|, |u_y|)``, whose larger component is 1.
"""

from __future__ import annotations

import copy
import types
from collections.abc import Callable
from typing import Protocol

import numpy as np

from needsrl.configs import InputError
from needsrl.policies.cover import Hide
from needsrl.policies.planning import (
    FieldCache,
    Lookahead,
    avoidance,
    best_heading,
    blocked,
    full_speed,
    unit,
)
from needsrl.policies.pursuit import GreedyPursuit, Intercept, LastSeen
from needsrl.world.config import TARGET, TEAM
from needsrl.world.state import WorldState


class Policy(Protocol):
    """What the env and the tools accept as a scripted policy."""

    def __call__(self, state: WorldState, agent: str) -> np.ndarray: ...


class RandomWalk:
    """A persistent random walk: the heading drifts by Gaussian turns, walls repel."""

    def __init__(self, turn_std: float = 0.6, rng: np.random.Generator | None = None) -> None:
        self.turn_std = turn_std
        self.rng = rng or np.random.default_rng(0)
        self.angle: dict[str, float] = {}

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.angle = {}

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        a = self.angle.get(agent)
        a = self.rng.uniform(-np.pi, np.pi) if a is None else a + self.rng.normal(0, self.turn_std)
        self.angle[agent] = a
        v = np.array([np.cos(a), np.sin(a)]) + 2.0 * avoidance(state, agent)
        return np.clip(full_speed(v), -1.0, 1.0).astype(np.float32)


class ToDestination:
    """Along the shortest clear path to the target's destination (target only).

    Follows a :class:`CostField` of the destination, so it goes around obstacles instead of
    stalling in front of them; it stops within ``arrive`` m of the destination.
    """

    def __init__(self, arrive: float = 0.2) -> None:
        self.arrive = arrive
        self.fields = FieldCache()

    def reset(self, rng: np.random.Generator) -> None:
        self.fields.clear()

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise InputError(f"to_destination drives {TARGET!r} only, not {agent!r}")
        p, goal = state.positions[agent], state.destination
        if float(np.hypot(*(goal - p))) <= self.arrive:
            return np.zeros(2, np.float32)
        if blocked(state, agent, goal):
            v = best_heading(state, agent, self.fields.get(state, agent, goal))
        else:
            v = unit(goal - p) + 0.5 * avoidance(state, agent, 0.6)
        return np.clip(full_speed(v), -1.0, 1.0).astype(np.float32)


class Evasive:
    """Head for the destination while staying out of the pursuers' views (target only).

    Each step it picks the heading whose look-ahead point minimises the path cost to the
    destination (a :class:`CostField`) plus ``flee_weight`` times each team robot's threat:
    how far the point lies inside that robot's view range plus ``buffer`` m. The weight
    exceeds the field's cost per metre, so leaving a view beats progress to the destination.
    When the path to the destination leads into the UAV's view, the target instead circles
    the UAV just outside that range (pushing outwards while inside it) on the side the path
    leans to, until the way to the destination no longer crosses the view.
    """

    def __init__(self, flee_weight: float = 4.0, buffer: float = 2.0) -> None:
        self.flee_weight = flee_weight
        self.buffer = buffer
        self.fields = FieldCache()
        self.side: float | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self.fields.clear()
        self.side = None

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise InputError(f"evasive drives {TARGET!r} only, not {agent!r}")
        p = state.positions[agent]
        field = self.fields.get(state, agent, state.destination)
        pursuers = [
            (state.positions[a], state.config.robot(a).obs_range + self.buffer) for a in TEAM
        ]

        look = Lookahead(state, agent)
        q = look.points
        path_cost = field(q)
        threat = self.flee_weight * sum(
            np.maximum(reach - np.hypot(*(q - at).T), 0.0) for at, reach in pursuers
        )
        uav, reach = pursuers[0]
        out = p - uav
        dist = float(np.hypot(*out))
        path = look.best(path_cost)
        if 1e-6 < dist < reach + 0.5 and float(path @ out) < 0:
            # The way on leads into the UAV's view: go around it instead, on the side the
            # path leans to; the other way when a wall or obstacle blocks that side.
            u = out / dist
            t = np.array([-u[1], u[0]])
            if self.side is None:
                self.side = 1.0 if float(path @ t) >= 0 else -1.0
            for _ in range(2):
                want = unit(self.side * t + min(max(reach - dist, 0.0), 2.0) * u)
                v = look.best(threat - (q - p) @ want)
                if float(v @ want) > 0.3:
                    break
                self.side = -self.side
        else:
            self.side = None
            v = look.best(path_cost + threat)
        return np.clip(full_speed(v), -1.0, 1.0).astype(np.float32)


class Flee:
    """Run from the UGV at full speed, walls and obstacles repelling (target only).

    Privileged like every script: a bound on what plain flight from the ground pursuer
    buys (the UAV is faster and sees farther, so it is not fled from).
    """

    def reset(self, rng: np.random.Generator) -> None:
        """Nothing to reset: it keeps no state."""

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise InputError(f"flee drives {TARGET!r} only, not {agent!r}")
        away = unit(state.positions[agent] - state.positions[TEAM[1]])
        v = away + 2.0 * avoidance(state, agent)
        return np.clip(full_speed(v), -1.0, 1.0).astype(np.float32)


POLICIES: dict[str, Callable[[], Policy]] = {
    "random_walk": RandomWalk,
    "to_destination": ToDestination,
    "evasive": Evasive,
    "flee": Flee,
    "hide": Hide,
    "greedy_pursuit": GreedyPursuit,
    "intercept": Intercept,
    "last_seen": LastSeen,
}
"""Scripted policies by name; each entry builds a fresh policy."""
TARGET_POLICIES = tuple(sorted(set(POLICIES) - {"greedy_pursuit", "intercept", "last_seen"}))
"""The names of the scripted policies that can drive the target."""
TEAM_POLICIES = ("greedy_pursuit", "intercept", "last_seen", "random_walk")
"""The names of the scripted policies that can drive UAV and UGV."""


def make_policy(policy: str | Policy | type, fresh: bool = False) -> Policy:
    """A policy from its name in :data:`POLICIES` or a class (a fresh instance each call),
    or a callable: passed through, or with ``fresh=True`` a deep copy of a callable instance.

    ``fresh`` gives the caller a policy of its own: a stateful instance (such as
    ``Evasive()``, which caches cost fields and its side choice) cannot serve two worlds
    at once. Plain functions are taken as stateless and always passed through. The env
    builds one policy per world with it (see ``TrackingCore``).
    """
    if isinstance(policy, type):
        return policy()
    if callable(policy):
        if not fresh or isinstance(policy, types.FunctionType | types.BuiltinFunctionType):
            return policy
        try:
            return copy.deepcopy(policy)
        except Exception as err:
            raise InputError(
                f"policy: cannot copy {policy!r} for another world ({err}); allowed: a name, "
                "a class, a plain function or a callable that copy.deepcopy can copy"
            ) from err
    if policy not in POLICIES:
        raise InputError(
            f"policy: got {policy!r}; allowed: one of {sorted(POLICIES)}, a class or a callable"
        )
    return POLICIES[policy]()


def reset_policy(policy: Policy, rng: np.random.Generator) -> None:
    """Call ``policy.reset(rng)`` when the policy has one (plain functions need not)."""
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(rng)
