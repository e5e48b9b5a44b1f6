"""Scripted policies for any robot, all behind one interface.

A policy is a callable ``policy(state, agent) -> action`` with ``action`` a float32 ``(2,)``
in ``[-1, 1]`` (the env's action space), plus ``reset(rng)`` called at each episode start.
Scripted policies read the privileged :class:`WorldState`; they are baselines and opponents,
not observers. Any plain function ``f(state, agent)`` can stand in for one.

The action is scaled per axis by the robot's ``max_speed`` (Table 1 gives per-axis limits),
so a diagonal move can reach ``sqrt(2) * max_speed``; the scripts use that: full speed in a
direction ``u`` is the action ``u / max(|u_x|, |u_y|)``, whose larger component is 1.
"""

from __future__ import annotations

import copy
import math
import types
from collections.abc import Callable, Mapping
from numbers import Real
from typing import Protocol

import numpy as np

from needsrl.configs import InputError
from needsrl.policies.cover import Hide
from needsrl.policies.planning import CostField, Lookahead, best_heading, full_speed
from needsrl.world.config import TARGET, TEAM, UAV
from needsrl.world.geometry import segment_hits_box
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
        for a, g in zip(away[near], gap[near], strict=True):
            push += _unit(a) * (1.0 - max(g, 0.0) / influence)
    return push


def _blocked(state: WorldState, agent: str, goal: np.ndarray) -> bool:
    """Whether the straight line to ``goal`` crosses an obstacle of the robot's layer."""
    layout = state.layout
    mask = layout.tall if agent == UAV else np.ones(len(layout.obstacles), bool)
    if not mask.any():
        return False
    margin = state.config.robot(agent).radius
    hits = segment_hits_box(
        state.positions[agent], np.asarray(goal), layout.lo[mask] - margin, layout.hi[mask] + margin
    )
    return bool(hits.any())


class _Fields:
    """Per-robot cache of :class:`CostField` s, rebuilt when layout or goal change."""

    def __init__(self) -> None:
        self.cache: dict[str, CostField] = {}

    def clear(self) -> None:
        self.cache = {}

    def get(
        self, state: WorldState, agent: str, goal: np.ndarray, tolerance: float = 0.0
    ) -> CostField:
        field = self.cache.get(agent)
        if (
            field is None
            or field.layout is not state.layout
            or float(np.hypot(*(field.goal - goal))) > tolerance
        ):
            radius = state.config.robot(agent).radius
            field = CostField(state.layout, goal, radius + 0.1, aerial=agent == UAV)
            self.cache[agent] = field
        return field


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
        self.fields = _Fields()

    def reset(self, rng: np.random.Generator) -> None:
        self.fields.clear()

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent != TARGET:
            raise InputError(f"to_destination drives {TARGET!r} only, not {agent!r}")
        p, goal = state.positions[agent], state.destination
        if float(np.hypot(*(goal - p))) <= self.arrive:
            return np.zeros(2, np.float32)
        if _blocked(state, agent, goal):
            v = best_heading(state, agent, self.fields.get(state, agent, goal))
        else:
            v = _unit(goal - p) + 0.5 * avoidance(state, agent, 0.6)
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
        self.fields = _Fields()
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
                want = _unit(self.side * t + min(max(reach - dist, 0.0), 2.0) * u)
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
        away = _unit(state.positions[agent] - state.positions[TEAM[1]])
        v = away + 2.0 * avoidance(state, agent)
        return np.clip(full_speed(v), -1.0, 1.0).astype(np.float32)


def _distance(d: object) -> bool:
    """Whether ``d`` is a finite real number >= 0 (not a bool, not a string)."""
    return isinstance(d, Real) and not isinstance(d, bool) and math.isfinite(d) and d >= 0


class GreedyPursuit:
    """Head for the target's current position, stopping at the best tracking distance d*.

    Team robots only; the speed falls linearly from full (per axis: ``sqrt(2) * max_speed``
    on a diagonal) to 0 at ``d*`` over ``slow_down`` metres.
    When an obstacle of the robot's layer blocks the straight line, it follows a
    :class:`CostField` to the target, replanned once the target moved ``replan`` m.
    ``stop``: where a robot stops instead of its d*, in metres, by agent id (the others
    stop at d*); for measuring what another distance buys, the rewards keep d*.
    """

    def __init__(
        self, slow_down: float = 1.0, replan: float = 1.0, stop: Mapping[str, float] | None = None
    ) -> None:
        self.slow_down = slow_down
        self.replan = replan
        allowed = f"allowed: a mapping of {TEAM} to finite distances >= 0 in metres"
        if stop is not None and not isinstance(stop, Mapping):
            raise InputError(f"stop: got {stop!r}; {allowed}")
        self.stop = dict(stop or {})
        bad = {a: d for a, d in self.stop.items() if a not in TEAM or not _distance(d)}
        if bad:
            raise InputError(f"stop: got {bad}; {allowed}")
        self.fields = _Fields()

    def reset(self, rng: np.random.Generator) -> None:
        self.fields.clear()

    name = "greedy_pursuit"

    def goal(self, state: WorldState, agent: str) -> np.ndarray:
        """Where the robot heads: the target's current position."""
        return state.positions[TARGET]

    def __call__(self, state: WorldState, agent: str) -> np.ndarray:
        if agent not in TEAM:
            raise InputError(f"{self.name} drives team robots {TEAM}, not {agent!r}")
        robot = state.config.robot(agent)
        goal = self.goal(state, agent)
        delta = goal - state.positions[agent]
        d = float(np.hypot(*delta))
        # Fraction of full speed, in action units: the ramp to d* keeps the per-axis scale.
        stop = self.stop.get(agent, robot.best_distance)
        speed = float(np.clip((d - stop) / self.slow_down, -1, 1))
        if speed > 0 and _blocked(state, agent, goal):
            # An obstacle of its layer in the way: follow the path around it instead.
            field = self.fields.get(state, agent, goal, tolerance=self.replan)
            heading = best_heading(state, agent, field)
            return np.clip(full_speed(heading) * speed, -1.0, 1.0).astype(np.float32)
        a = full_speed(delta) * speed + 1.5 * avoidance(state, agent)
        return np.clip(a, -1.0, 1.0).astype(np.float32)


class Intercept(GreedyPursuit):
    """Head for where the target will be: its position plus its velocity times a lead time
    (the time this robot needs to cover the distance, at most ``max_lead`` s), stopping at
    d* as :class:`GreedyPursuit` does. The target's sparring team: the evaluation's
    ``greedy_pursuit`` stays an opponent the learning target never trained against.
    """

    name = "intercept"

    def __init__(self, max_lead: float = 1.5, slow_down: float = 1.0, replan: float = 1.0):
        super().__init__(slow_down, replan)
        self.max_lead = max_lead

    def goal(self, state: WorldState, agent: str) -> np.ndarray:
        p, q = state.positions[agent], state.positions[TARGET]
        speed = state.config.robot(agent).max_speed
        lead = min(float(np.hypot(*(q - p))) / speed, self.max_lead)
        ahead = q + state.velocities[TARGET] * lead
        half = state.layout.half - state.config.robot(agent).radius  # stay inside the arena
        return np.clip(ahead, -half, half)


class LastSeen(GreedyPursuit):
    """:class:`GreedyPursuit` that knows only what the robot's observation holds: a fair
    scripted rival for learned teams, which know no more.

    While the robot knows where the target is (``state.team_robot_knows_target``: its own
    camera sees it, or its mate's does and the two are within ``comm_range``) it heads for
    the target, and estimates the target's velocity from the last two sightings (the
    displacement over the time between them; zero after the first). Out of sight it heads
    for the last sighting moved on by that velocity for the time since, at most
    ``max_lead`` s (set once, not tuned: past a few seconds a heading says little of where
    a target went), inside the arena. Before any sighting it holds its position. It plans
    round obstacles with the whole layout, as every script does (the learned robots see
    their maps only). Every other script is privileged: it reads where the target is.
    """

    name = "last_seen"

    def __init__(self, max_lead: float = 3.0, slow_down: float = 1.0, replan: float = 1.0):
        super().__init__(slow_down, replan)
        self.max_lead = max_lead
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.seen_at: np.ndarray | None = None
        self.seen_step = -1
        self.velocity = np.zeros(2)

    def goal(self, state: WorldState, agent: str) -> np.ndarray:
        dt = state.config.decision_dt
        if state.team_robot_knows_target(agent) and state.step != self.seen_step:
            q = state.positions[TARGET]
            if self.seen_at is not None and self.seen_step < state.step:
                self.velocity = (q - self.seen_at) / ((state.step - self.seen_step) * dt)
            self.seen_at, self.seen_step = q.copy(), state.step
        if self.seen_at is None:  # not seen yet this episode
            return state.positions[agent]
        lead = min((state.step - self.seen_step) * dt, self.max_lead)
        half = state.layout.half - state.config.robot(agent).radius
        return np.clip(self.seen_at + self.velocity * lead, -half, half)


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
