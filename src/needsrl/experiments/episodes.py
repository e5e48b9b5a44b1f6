"""The one episode loop of evaluation, rendering and checkpoint selection.

Batch ``k`` of a run of episodes resets the vector env with seed ``seed + k * num_envs``, so
world ``i`` of it plays episode ``k * num_envs + i`` with env seed ``seed + that index``
whatever the batch size: rendering episode 0 with one world replays evaluation episode 0.
That holds for mean actions and scripted teams other than ``random``; sampled actions and
the ``random`` team draw one batch at a time, so they depend on the batch size.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch

from needsrl.agents.networks import LSTMState
from needsrl.agents.runtime import Decision, NeedsAgents, to_torch
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.policies import Policy, make_policy, reset_policy
from needsrl.world.config import TEAM


class Actor(Protocol):
    """Chooses every agent's actions ``[N, 2]`` in ``N`` worlds."""

    def reset(self, env: VectorTrackingEnv, seed: int) -> None: ...

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]: ...


class NetworkActor:
    """The trained networks of the env's agents; mean actions unless ``sampled``.

    Sampled actions come from torch's global generator, seeded with each batch's seed, so a
    sampled evaluation is reproducible; mean actions draw no random numbers at all.
    """

    def __init__(self, agents: NeedsAgents, sampled: bool = False) -> None:
        self.agents, self.sampled = agents, sampled
        self.states: dict[str, LSTMState] = {}
        self.starts = torch.ones(0)
        self.names: list[str] = []
        self.last: dict[str, Decision] = {}
        """The decisions of the latest call (predictions included), per agent."""

    def reset(self, env: VectorTrackingEnv, seed: int) -> None:
        # The env's agents that have a network here (JointActor gives the rest to others).
        self.names = [a for a in env.possible_agents if a in self.agents.networks]
        self.states = self.agents.initial_states(env.num_envs)
        self.starts = torch.ones(env.num_envs)
        if self.sampled:
            torch.manual_seed(seed)

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        t_obs = {a: to_torch(obs[a]) for a in self.names}
        with torch.inference_mode():
            dec = self.agents.act(
                t_obs, self.states, self.starts, deterministic=not self.sampled, agents=self.names
            )
        self.states = {a: d.state for a, d in dec.items()}
        self.starts = torch.zeros_like(self.starts)
        self.last = dec
        return {a: d.action.numpy() for a, d in dec.items()}


class ScriptedTeam:
    """UAV and UGV driven by a scripted policy (a name, or a policy instance, copied for
    each world and robot), ``random`` (uniform) or ``static``."""

    def __init__(self, team: str | Policy) -> None:
        self.team = team
        self.env: VectorTrackingEnv | None = None
        self.policies: dict[tuple[int, str], Any] = {}
        self.rng = np.random.default_rng(0)

    def reset(self, env: VectorTrackingEnv, seed: int) -> None:
        self.env, self.rng = env, np.random.default_rng(seed)
        if self.team in ("random", "static"):
            return
        self.policies = {
            (b, a): make_policy(self.team, fresh=True) for b in range(env.num_envs) for a in TEAM
        }
        for (b, _), policy in self.policies.items():
            reset_policy(policy, np.random.default_rng(seed + b))

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        assert self.env is not None, "reset() first"
        n = self.env.num_envs
        if self.team == "random":
            return {a: self.rng.uniform(-1, 1, (n, 2)) for a in TEAM}
        if self.team == "static":
            return {a: np.zeros((n, 2)) for a in TEAM}
        states = [self.env.world_state(b) for b in range(n)]
        return {a: np.stack([self.policies[b, a](states[b], a) for b in range(n)]) for a in TEAM}


class JointActor:
    """Several actors side by side, each choosing for its own agents (e.g. a scripted team
    against a trained target network)."""

    def __init__(self, *actors: Actor) -> None:
        self.actors = actors

    def reset(self, env: VectorTrackingEnv, seed: int) -> None:
        for actor in self.actors:
            actor.reset(env, seed)

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for actor in self.actors:
            out.update(actor(obs))
        return out


@dataclass
class EpisodeLog:
    """Per-episode outcomes, in episode order."""

    success: list[bool] = field(default_factory=list)
    tracked_fraction: list[float] = field(default_factory=list)
    returns: dict[str, list[float]] = field(default_factory=dict)
    """Per agent of the env, one return per episode."""
    in_view: dict[str, list[float]] = field(default_factory=dict)
    """Per team robot, the fraction of each episode's steps in which it saw the target."""
    team_terms: list[list[float]] = field(default_factory=list)
    """Per episode, the team's return split by need (Eq. 6 summed over UAV and UGV): mu N_E,
    gamma N_R and epsilon N_G, in :data:`NEED_TERMS` order; they add up to the team
    return."""

    def summary(self) -> dict[str, Any]:
        """Means over the episodes: success, tracked fraction, team and per-agent returns."""
        team_returns = self._team_returns()
        return {
            "episodes": len(self.success),
            "success_rate": float(np.mean(self.success)),
            "tracked_fraction": float(np.mean(self.tracked_fraction)),
            "team_return": float(np.mean(team_returns)),
            "returns": {a: float(np.mean(r)) for a, r in self.returns.items()},
            "in_view_fraction": {a: float(np.mean(v)) for a, v in self.in_view.items()},
            "team_terms": dict(zip(NEED_TERMS, np.mean(self.team_terms, 0).tolist(), strict=True))
            if self.team_terms
            else {},
        }

    def per_episode(self) -> dict[str, list[float]]:
        """Each episode's success (0 or 1), tracked fraction and team return, in episode
        order: what a paired comparison of two teams on the same episodes needs."""
        return {
            "success": [float(s) for s in self.success],
            "tracked_fraction": list(self.tracked_fraction),
            "team_return": self._team_returns().tolist(),
        }

    def _team_returns(self) -> np.ndarray:
        """Per episode, the UAV's and UGV's returns summed (the team return)."""
        return np.sum([self.returns[a] for a in TEAM if a in self.returns], axis=0)


NEED_TERMS = ("existence", "relatedness", "growth")
"""The three parts of a robot's Eq. 6 reward, in the order of the env's ``needs``."""

StepHook = Callable[[VectorTrackingEnv, dict, dict], None]
"""``hook(env, rewards, infos)`` after every step, before the env's autoreset is visible."""


def play_episodes(
    env: VectorTrackingEnv,
    episodes: int,
    actor: Actor,
    seed: int,
    on_step: StepHook | None = None,
) -> EpisodeLog:
    """Play ``episodes`` episodes in batches of ``env.num_envs`` worlds (see module doc)."""
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InputError(f"episodes: got {episodes!r}; allowed: an integer >= 1")
    if env.autoreset:  # the last step's infos would be the next episode's
        raise InputError("env: play_episodes needs autoreset=False; allowed: such an env")
    with one_torch_thread():
        return _play(env, episodes, actor, seed, on_step)


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Torch on one thread inside, restored after: evaluation batches are small, and on a
    shared machine a second thread fights the other processes for the cores (measured 8x
    slower beside a training run; the trainer's inference runs on one thread too)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _play(
    env: VectorTrackingEnv, episodes: int, actor: Actor, seed: int, on_step: StepHook | None
) -> EpisodeLog:
    n, agents = env.num_envs, env.possible_agents
    team = [a for a in TEAM if a in agents]
    log = EpisodeLog(returns={a: [] for a in agents}, in_view={a: [] for a in team})
    weights = {a: np.asarray(env.config.robot(a).need_weights) for a in team}
    played = 0
    while played < episodes:
        batch_seed = seed + played
        obs, _ = env.reset(seed=batch_seed)
        actor.reset(env, batch_seed)
        total = {a: np.zeros(n) for a in agents}
        seen = {a: np.zeros(n) for a in team}
        terms = np.zeros((n, 3))
        steps = 0
        while True:
            obs, rewards, _, truncations, infos = env.step(actor(obs))
            if on_step is not None:
                on_step(env, rewards, infos)
            for a in agents:
                total[a] += rewards[a]
            for a in team:
                seen[a] += infos[a]["in_view"]
                terms += infos[a]["needs"] * weights[a]
            steps += 1
            if truncations[agents[0]].all():
                break
        take = min(n, episodes - played)
        final = infos["final_info"][agents[0]]
        log.success += final["success"][:take].tolist()
        log.tracked_fraction += final["tracked_fraction"][:take].tolist()
        for a in agents:
            log.returns[a] += total[a][:take].tolist()
        for a in team:
            log.in_view[a] += (seen[a][:take] / steps).tolist()
        if team:
            log.team_terms += terms[:take].tolist()
        played += take
    return log
