"""Scripted policies for any robot, all behind one interface.

A policy is a callable ``policy(state, agent) -> action`` with ``action`` a float32 ``(2,)``
in ``[-1, 1]`` (the env's action space), plus ``reset(rng)`` called at each episode start.
Scripted policies read the privileged :class:`WorldState`; they are baselines and opponents,
not observers. Any plain function ``f(state, agent)`` can stand in for one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from needsrl.world.config import TARGET, TEAM, UAV
from needsrl.world.state import WorldState


class Policy(Protocol):
    """What the env and the tools accept as a scripted policy."""

    def __call__(self, state: WorldState, agent: str) -> np.ndarray: ...


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else np.zeros(2)


def avoidance(state: WorldState, agent: str, influence: float = 1.5) -> np.ndarray:
    """Repulsion from walls and the obstacles of the robot's layer within ``influence`` m.

    Each hazard pushes along its outward normal with strength ``1 - clearance / influence``.
    """
    p = state.positions[agent]
    layout = state.layout
    radius = state.config.robot(agent).radius
    push = np.zeros(2)
    half = layout.half
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            gap = half - sign * p[axis] - radius
            if gap < influence:
                push[axis] -= sign * (1.0 - max(gap, 0.0) / influence)
    mask = layout.tall if agent == UAV else np.ones(len(layout.obstacles), bool)
    if mask.any():
        nearest = np.clip(p, layout.lo[mask], layout.hi[mask])  # [N, 2]
        away = p - nearest
        gap = np.hypot(away[:, 0], away[:, 1]) - radius
        near = gap < influence
        for a, g in zip(away[near], gap[near]):
            push += _unit(a) * (1.0 - max(g, 0.0) / influence)
    return push


def to_action(velocity: np.ndarray, state: WorldState, agent: str) -> np.ndarray:
    """A desired velocity in m/s -> the env action (per-axis scaled, clipped)."""
    a = velocity / state.config.robot(agent).max_speed
    return np.clip(a, -1.0, 1.0).astype(np.float32)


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
        speed = state.config.robot(agent).max_speed
        v = np.array([np.cos(a), np.sin(a)]) + 2.0 * avoidance(state, agent)
        return to_action(_unit(v) * speed, state, agent)


class ToDestination:
    """Straight for the target's destination, around obstacles (target only)."""

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise ValueError(f"to_destination drives {TARGET!r} only, not {agent!r}")
        p = state.positions[agent]
        v = _unit(state.destination - p) + 1.5 * avoidance(state, agent)
        return to_action(_unit(v) * state.config.robot(agent).max_speed, state, agent)


class Evasive:
    """Flee the pursuers while heading for the destination, avoiding obstacles (target only).

    Each team robot within ``flee_radius`` pushes the target away with weight
    ``1 - d / flee_radius``; the pull to the destination is constant.
    """

    def __init__(self, flee_radius: float = 12.0, flee_weight: float = 2.0) -> None:
        self.flee_radius = flee_radius
        self.flee_weight = flee_weight

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise ValueError(f"evasive drives {TARGET!r} only, not {agent!r}")
        p = state.positions[agent]
        flee = np.zeros(2)
        for pursuer in TEAM:
            away = p - state.positions[pursuer]
            d = float(np.hypot(*away))
            if d < self.flee_radius:
                flee += _unit(away) * (1.0 - d / self.flee_radius)
        v = _unit(state.destination - p) + self.flee_weight * flee + 2.0 * avoidance(state, agent)
        return to_action(_unit(v) * state.config.robot(agent).max_speed, state, agent)


class GreedyPursuit:
    """Head for the target's current position, stopping at the best tracking distance d*.

    Team robots only; the speed falls linearly to 0 at ``d*`` over ``slow_down`` metres.
    """

    def __init__(self, slow_down: float = 1.0) -> None:
        self.slow_down = slow_down

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent not in TEAM:
            raise ValueError(f"greedy_pursuit drives team robots {TEAM}, not {agent!r}")
        robot = state.config.robot(agent)
        delta = state.positions[TARGET] - state.positions[agent]
        d = float(np.hypot(*delta))
        speed = robot.max_speed * float(np.clip((d - robot.best_distance) / self.slow_down, -1, 1))
        v = _unit(delta) * speed + 1.5 * robot.max_speed * avoidance(state, agent)
        return to_action(v, state, agent)


POLICIES: dict[str, Callable[[], Policy]] = {
    "random_walk": RandomWalk,
    "to_destination": ToDestination,
    "evasive": Evasive,
    "greedy_pursuit": GreedyPursuit,
}
"""Scripted policies by name; each entry builds a fresh policy."""


def make_policy(policy: str | Policy) -> Policy:
    """A policy from its name in :data:`POLICIES`, or a callable passed through."""
    if callable(policy):
        return policy
    if policy not in POLICIES:
        raise ValueError(
            f"policy: got {policy!r}; allowed: one of {sorted(POLICIES)} or a callable"
        )
    return POLICIES[policy]()


def reset_policy(policy: Policy, rng: np.random.Generator) -> None:
    """Call ``policy.reset(rng)`` when the policy has one (plain functions need not)."""
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(rng)
