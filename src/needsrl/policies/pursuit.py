"""Scripted team policies: pursuers of the target, by where they head.

:class:`GreedyPursuit` heads for the target's current position, :class:`Intercept` for
where it will be, both privileged (they read where the target is); :class:`LastSeen` only
for what the robot's observation holds. All plan round obstacles with the whole layout.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Real

import numpy as np

from needsrl.configs import InputError
from needsrl.policies.planning import FieldCache, avoidance, best_heading, blocked, full_speed
from needsrl.world.config import TARGET, TEAM
from needsrl.world.state import WorldState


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
        self.fields = FieldCache()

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
        if speed > 0 and blocked(state, agent, goal):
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
