"""The world kinds of a training run: who plays whom in each of its worlds.

Self-play worlds come first, then the target's sparring worlds (a scripted team drives UAV
and UGV: ``target_sparring_fraction``), the pool's past-team and past-target worlds
(``pool_fraction`` each), then the team's sparring worlds (a scripted target:
``sparring_fraction``). A side's PPO learns from the worlds where its networks play and
never sees the others' data. The scripted sides are reset at each episode start from the
run's seed, the world and the step, so a run is deterministic under its seed and a resume
(which always starts on an episode boundary) restarts them exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from needsrl.configs import InputError
from needsrl.policies import Policy, make_policy, reset_policy
from needsrl.training.config import TrainConfig
from needsrl.world.config import TARGET, TEAM
from needsrl.world.state import WorldState

SELF_PLAY, SCRIPTED_TEAM, SCRIPTED_TARGET, PAST_TEAM, PAST_TARGET = 0, 1, 2, 3, 4
"""World kinds: both sides learn; a scripted team (the target's sparring worlds); a
scripted target (the team's sparring worlds); a frozen past team, a frozen past target
(the opponent pool, training/pool.py). Indices into ``rollout.KIND_SUFFIX``."""


def _columns(mask: np.ndarray) -> np.ndarray | slice:
    """A robot's columns of the ``[T, N]`` rollout: its worlds, or all of them as a slice."""
    return slice(None) if mask.all() else np.flatnonzero(mask)


class SparringWorlds:
    """The kind of each of a run's ``num_envs`` worlds and the scripted sides that play."""

    def __init__(self, cfg: TrainConfig, has_world_state: bool) -> None:
        n, s_team, s_target = cfg.num_envs, cfg.sparring_worlds, cfg.target_sparring_worlds
        p = cfg.pool_worlds
        if (s_team or s_target) and not has_world_state:
            raise InputError(
                "sparring_fraction / target_sparring_fraction: a scripted sparring side needs "
                "the tracking world's state; set both to 0 for this env"
            )
        self.seed = cfg.seed
        self.sparring = np.arange(n - s_team, n)  # a scripted target
        self.past_target = np.arange(n - s_team - p, n - s_team)
        self.past_team = np.arange(n - s_team - 2 * p, n - s_team - p)
        start = n - s_team - 2 * p - s_target
        self.target_sparring = np.arange(start, start + s_target)  # a scripted team
        self.kinds = np.full(n, SELF_PLAY, np.int8)  # [N]: who plays in each world
        self.kinds[self.target_sparring] = SCRIPTED_TEAM
        self.kinds[self.past_team] = PAST_TEAM
        self.kinds[self.past_target] = PAST_TARGET
        self.kinds[self.sparring] = SCRIPTED_TARGET
        # [N]: the learning network drives the target / the team there.
        self.learned = ~np.isin(self.kinds, (SCRIPTED_TARGET, PAST_TARGET))
        self.team_learns = ~np.isin(self.kinds, (SCRIPTED_TEAM, PAST_TEAM))
        # (world, {agent: policy}): the scripted side of every sparring world.
        self.scripted: list[tuple[int, dict[str, Policy]]] = [
            (int(b), {TARGET: make_policy(cfg.sparring_policy)}) for b in self.sparring
        ]
        self.scripted += [
            (int(b), {a: make_policy(cfg.target_sparring_policy) for a in TEAM})
            for b in self.target_sparring
        ]

    def columns(self, agent: str) -> np.ndarray | slice:
        """The worlds whose data ``agent``'s PPO learns from: those where its network plays."""
        return _columns(self.learned if agent == TARGET else self.team_learns)

    def count(self, agent: str) -> int:
        """How many worlds ``agent``'s PPO learns from."""
        mask = self.learned if agent == TARGET else self.team_learns
        return int(mask.sum())

    def override(
        self,
        actions: dict[str, np.ndarray],
        world_states: Callable[[list[int]], list[WorldState]],
        starts: np.ndarray,
        step: int,
    ) -> dict[str, np.ndarray]:
        """``actions`` (per agent ``[N, 2]``) with the scripted sides' rows replaced.

        ``world_states(worlds)`` gives those worlds' :class:`WorldState` (one call a step:
        one round trip to an env whose worlds live in subprocesses); ``starts [N]`` marks
        the worlds whose episode starts now (their policies are reset); ``step`` is the
        run's env-step count, part of the reset seed.
        """
        actions = {a: v.copy() for a, v in actions.items()}
        states = world_states([b for b, _ in self.scripted])
        for (b, policies), state in zip(self.scripted, states, strict=True):
            for k, (a, policy) in enumerate(policies.items()):
                if starts[b]:
                    seed = [self.seed, b, step]
                    reset_policy(policy, np.random.default_rng(seed + ([k] if k else [])))
                actions[a][b] = policy(state, a)
        return actions
