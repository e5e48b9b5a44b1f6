"""Rollout storage ``[T, N, ...]`` per robot and GAE with truncation bootstrapping."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from gymnasium import spaces

from needsrl.agents.runtime import Decision
from needsrl.world.config import TEAM


@dataclass
class RobotRollout:
    """One robot's rollout: every array is ``[T, N, ...]`` (T steps of N worlds)."""

    obs: dict[str, torch.Tensor]
    actions: torch.Tensor
    log_probs: torch.Tensor
    values: torch.Tensor
    rewards: torch.Tensor
    """Rewards; at a truncated step it also holds gamma * V(final observation)."""
    starts: torch.Tensor
    """1 where the observation is an episode's first (the LSTM state is zeroed there)."""
    mate_predictions: torch.Tensor
    """The teammate's prediction the robot received at each step (an input, not a target)."""
    labels: torch.Tensor
    """The other side's true need shares: the training label of L^N."""
    init_states: tuple[torch.Tensor, torch.Tensor]
    """LSTM ``(h, c)`` at the start of each sequence: ``[T / L, N, D]``."""
    advantages: torch.Tensor = field(default_factory=lambda: torch.zeros(0))
    returns: torch.Tensor = field(default_factory=lambda: torch.zeros(0))

    @staticmethod
    def allocate(space: spaces.Dict, steps: int, n: int, seq_len: int, dim: int) -> RobotRollout:
        def zeros(*shape: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.zeros(steps, n, *shape, dtype=dtype)

        obs = {
            k: zeros(*s.shape, dtype=torch.uint8 if s.dtype == np.uint8 else torch.float32)
            for k, s in space.spaces.items()
        }
        chunks = steps // seq_len
        return RobotRollout(
            obs=obs,
            actions=zeros(2),
            log_probs=zeros(),
            values=zeros(),
            rewards=zeros(),
            starts=zeros(),
            mate_predictions=zeros(3),
            labels=zeros(3),
            init_states=(torch.zeros(chunks, n, dim), torch.zeros(chunks, n, dim)),
        )

    def store(
        self,
        t: int,
        seq_len: int,
        obs: dict[str, torch.Tensor],
        decision: Decision,
        reward: torch.Tensor,
        starts: torch.Tensor,
        state: tuple[torch.Tensor, torch.Tensor],
        labels: np.ndarray,
        cols: np.ndarray | slice,
    ) -> None:
        """Write step ``t`` from the all-worlds ``[N_all, ...]`` arrays, this robot's worlds'
        columns ``cols`` only; ``state``: the LSTM ``(h, c)`` the step's decision started
        from, kept where a training sequence starts (each starts from the rollout's state)."""
        if t % seq_len == 0:
            self.init_states[0][t // seq_len] = state[0][cols]
            self.init_states[1][t // seq_len] = state[1][cols]
        for k, v in obs.items():
            self.obs[k][t] = v[cols]
        self.actions[t] = decision.action[cols]
        self.log_probs[t] = decision.log_prob[cols]
        self.values[t] = decision.value[cols]
        self.rewards[t] = reward[cols]
        self.starts[t] = starts[cols]
        self.mate_predictions[t] = decision.mate_prediction[cols]
        self.labels[t] = torch.from_numpy(labels[cols]).float()


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    starts: torch.Tensor,
    last_value: torch.Tensor,
    last_start: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates ``[T, N]`` and returns.

    An episode ends after step ``t`` when the next observation starts a new one
    (``starts[t + 1]``, or ``last_start`` after the last step); no value is carried across
    it. A truncated episode's bootstrap, gamma * V(final observation), is already in its last
    reward, so truncation and termination need no separate case here.
    """
    steps = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(last_value)
    for t in reversed(range(steps)):
        if t == steps - 1:
            next_value, next_start = last_value, last_start
        else:
            next_value, next_start = values[t + 1], starts[t + 1]
        alive = 1.0 - next_start
        delta = rewards[t] + gamma * next_value * alive - values[t]
        running = delta + gamma * lam * alive * running
        adv[t] = running
    return adv, adv + values


KIND_SUFFIX = ("", "_scripted_team", "_sparring", "_past_team", "_past_target")
"""Suffix of the ``charts/...`` metrics per world kind (``training.sparring``'s SELF_PLAY,
SCRIPTED_TEAM, SCRIPTED_TARGET, PAST_TEAM, PAST_TARGET): self-play unsuffixed, the target's
sparring worlds (a scripted team against the learning target), the team's (a scripted
target), and the opponent pool's (a frozen past team, a frozen past target)."""


class EpisodeStats:
    """Returns and outcomes of the episodes that end during one rollout, per world kind.

    ``kinds [N]`` holds each world's kind (an index into :data:`KIND_SUFFIX`), so every
    metric is logged per opponent: the team against the learning target and against the
    scripted one, the learning target against the learning team and the scripted one.
    """

    def __init__(self, agents: list[str], kinds: np.ndarray) -> None:
        self.agents, self.kinds = list(agents), np.asarray(kinds)
        self.running = {a: np.zeros(len(kinds)) for a in self.agents}
        self.ended: list[tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]] = []

    def add(self, rewards: dict[str, np.ndarray], infos: dict, done: np.ndarray) -> None:
        """One step's rewards ``[N]`` per agent; ``done [N]`` ends those worlds' episodes."""
        for a in self.agents:
            self.running[a] += rewards[a]
        if not done.any():
            return
        final = infos["final_info"][self.agents[0]]
        returns = {a: self.running[a][done].copy() for a in self.agents}
        self.ended.append(
            (self.kinds[done], returns, final["success"][done], final["tracked_fraction"][done])
        )
        for a in self.agents:
            self.running[a][done] = 0.0

    def summary(self) -> dict[str, float]:
        """``charts/...`` means of the episodes that ended, per world kind (none: empty)."""
        if not self.ended:
            return {}
        kinds = np.concatenate([e[0] for e in self.ended])
        success = np.concatenate([e[2] for e in self.ended])
        tracked = np.concatenate([e[3] for e in self.ended])
        returns = {a: np.concatenate([e[1][a] for e in self.ended]) for a in self.agents}
        team = [a for a in self.agents if a in TEAM]
        out: dict[str, float] = {}
        for kind, suffix in enumerate(KIND_SUFFIX):
            mask = kinds == kind
            if not mask.any():
                continue
            out[f"charts/success_rate{suffix}"] = float(success[mask].mean())
            out[f"charts/tracked_fraction{suffix}"] = float(tracked[mask].mean())
            out[f"charts/episodes{suffix}"] = int(mask.sum())
            out[f"charts/team_return{suffix}"] = float(sum(returns[a][mask].mean() for a in team))
            for a in self.agents:
                out[f"charts/return_{a}{suffix}"] = float(returns[a][mask].mean())
        return out
