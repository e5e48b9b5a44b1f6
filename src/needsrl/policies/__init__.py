"""Scripted policies for any robot (random_walk, to_destination, evasive, greedy_pursuit)."""

from needsrl.policies.scripted import (
    POLICIES,
    Evasive,
    GreedyPursuit,
    Policy,
    RandomWalk,
    ToDestination,
    make_policy,
    reset_policy,
)

__all__ = [
    "POLICIES",
    "Evasive",
    "GreedyPursuit",
    "Policy",
    "RandomWalk",
    "ToDestination",
    "make_policy",
    "reset_policy",
]
