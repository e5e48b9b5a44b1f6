"""Scripted policies for any robot (random_walk, to_destination, evasive, greedy_pursuit,
intercept, last_seen, flee, hide).

An env driving the target (``target_policy``) holds one policy per world: a name or a class
(e.g. ``Evasive``) builds a fresh instance for each; a callable instance (e.g.
``Evasive()``) drives world 0 itself and deep copies of it, taken when the env is built,
drive the others (a stateful policy caches cost fields and choices per episode, which one
instance cannot keep for several worlds); a plain function is shared, taken as stateless.
See :func:`make_policy`. The scripts move at full per-axis speed: ``sqrt(2) * max_speed``
on a diagonal (the action box is scaled per axis).
"""

from needsrl.policies.scripted import (
    POLICIES,
    TARGET_POLICIES,
    TEAM_POLICIES,
    Evasive,
    Flee,
    GreedyPursuit,
    Hide,
    Intercept,
    LastSeen,
    Policy,
    RandomWalk,
    ToDestination,
    make_policy,
    reset_policy,
)

__all__ = [
    "POLICIES",
    "TARGET_POLICIES",
    "TEAM_POLICIES",
    "Evasive",
    "Flee",
    "GreedyPursuit",
    "Hide",
    "Intercept",
    "LastSeen",
    "Policy",
    "RandomWalk",
    "ToDestination",
    "make_policy",
    "reset_policy",
]
