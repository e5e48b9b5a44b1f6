"""Rollout storage ``[T, N, ...]`` per robot and GAE with truncation bootstrapping."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from gymnasium import spaces

from needsrl.world.config import TARGET, TEAM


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


class EpisodeStats:
    """Returns and outcomes of the episodes that end during one rollout.

    ``learned [N]`` marks the worlds where the learning target plays; the others are
    sparring worlds. The target's return counts its own worlds only.
    """

    def __init__(self, agents: list[str], num_envs: int, learned: np.ndarray) -> None:
        self.agents, self.learned = list(agents), learned
        self.running = {a: np.zeros(num_envs) for a in self.agents}
        self.returns: dict[str, list[float]] = {a: [] for a in self.agents}
        self.success: list[float] = []
        self.tracked: list[float] = []
        self.sparring_team: list[float] = []
        self.sparring_success: list[float] = []

    def add(self, rewards: dict[str, np.ndarray], infos: dict, done: np.ndarray) -> None:
        """One step's rewards ``[N]`` per agent; ``done [N]`` ends those worlds' episodes."""
        for a in self.agents:
            self.running[a] += rewards[a]
        if not done.any():
            return
        own, sparring = done & self.learned, done & ~self.learned
        team = sum((self.running[a] for a in self.agents if a in TEAM), np.zeros(len(done)))
        for a in self.agents:
            counted = own if a == TARGET else done
            self.returns[a] += self.running[a][counted].tolist()
            self.running[a][done] = 0.0
        final = infos["final_info"][self.agents[0]]
        self.success += final["success"][own].tolist()
        self.tracked += final["tracked_fraction"][own].tolist()
        self.sparring_team += team[sparring].tolist()
        self.sparring_success += final["success"][sparring].tolist()

    def summary(self) -> dict[str, float]:
        """``charts/...`` means of the episodes that ended (empty when none did)."""
        out: dict[str, float] = {}
        if self.success:
            out["charts/success_rate"] = float(np.mean(self.success))
            out["charts/tracked_fraction"] = float(np.mean(self.tracked))
            out["charts/episodes"] = len(self.success)
            for a, r in self.returns.items():
                out[f"charts/return_{a}"] = float(np.mean(r))
            team = [a for a in self.agents if a in TEAM]
            out["charts/team_return"] = float(sum(np.mean(self.returns[a]) for a in team))
        if self.sparring_success:
            out["charts/success_rate_sparring"] = float(np.mean(self.sparring_success))
            out["charts/team_return_sparring"] = float(np.mean(self.sparring_team))
        return out
