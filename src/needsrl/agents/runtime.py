"""The agents' runtime: every robot decides at once, exchanging predictions within the team.

At each decision step each robot encodes its observation and predicts the other side's
needs; UAV and UGV then swap their predictions (only while linked, the env's ``comm`` flag)
and each aligns its own with its teammate's. The teammate's prediction arrives detached, so
each robot's gradient stays in its own network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from gymnasium import spaces

from needsrl.agents.config import AgentConfig
from needsrl.agents.networks import FixedNeeds, LSTMState, RobotNetwork
from needsrl.world.config import ROBOTS, TEAM, UAV, UGV

MATE = {UAV: UGV, UGV: UAV}


@dataclass
class Decision:
    """One robot's outputs for a batch of worlds ``[N, ...]``."""

    action: torch.Tensor
    log_prob: torch.Tensor
    value: torch.Tensor
    prediction: torch.Tensor
    """This robot's own prediction of the other side's need shares."""
    mate_prediction: torch.Tensor
    """The teammate's prediction it received (zeros when unlinked or not on the team)."""
    aligned: torch.Tensor
    """The aligned prediction that the decision module saw."""
    state: LSTMState


def to_torch(obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """One agent's batched numpy observation as tensors (zero-copy where possible)."""
    return {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in obs.items()}


def link_of(obs: dict[str, torch.Tensor]) -> torch.Tensor:
    """``[N, 1]`` the UAV-UGV link flag (zeros for the target)."""
    if "comm" in obs:
        return obs["comm"][:, :1]
    return torch.zeros(obs["vector"].shape[0], 1)


class NeedsAgents:
    """One :class:`RobotNetwork` per robot, keyed by agent id; no parameters shared.

    ``configs`` maps each agent id to its :class:`AgentConfig` (a run gives the team one and
    the target another); a single AgentConfig given is used for every robot. ``fixed`` maps
    agent ids to evaluation-time interventions (:class:`FixedNeeds`).
    """

    def __init__(
        self,
        obs_spaces: dict[str, spaces.Dict],
        configs: AgentConfig | dict[str, AgentConfig],
        agents: list[str],
        fixed: dict[str, FixedNeeds] | None = None,
        seed: int | None = None,
    ) -> None:
        """``seed``: initialise each network from its own stream (the seed and its place in
        ``ROBOTS``), so one robot's sizes never shift another's initial weights; without
        it the networks draw from torch's global generator, one after another."""
        self.agents = list(agents)
        if isinstance(configs, AgentConfig):
            configs = dict.fromkeys(self.agents, configs)
        self.configs = {a: configs[a] for a in self.agents}
        self.networks = {}
        for a in self.agents:
            with torch.random.fork_rng(devices=[], enabled=seed is not None):
                if seed is not None:
                    torch.manual_seed(seed * len(ROBOTS) + ROBOTS.index(a))
                self.networks[a] = RobotNetwork(obs_spaces[a], self.configs[a], a in TEAM)
        self.fixed = dict(fixed or {})

    def initial_states(self, n: int) -> dict[str, LSTMState]:
        return {a: net.initial_state(n) for a, net in self.networks.items()}

    def act(
        self,
        obs: dict[str, dict[str, torch.Tensor]],
        states: dict[str, LSTMState],
        starts: torch.Tensor,
        deterministic: bool = False,
        agents: list[str] | None = None,
    ) -> dict[str, Decision]:
        """Decide for ``agents`` (default: all) in ``N`` worlds; ``starts [N]`` reset states.

        Every robot encodes first; then UAV and UGV swap their predictions (detached, only
        while linked) and each decides.
        """
        agents = agents or self.agents
        encoded = {a: self.networks[a].encode(obs[a], states[a], starts) for a in agents}
        out = {}
        for a in agents:
            features, state, prediction = encoded[a]
            link = link_of(obs[a])
            mate = MATE.get(a)
            if mate is not None and mate in encoded:
                mate_pred = encoded[mate][2].detach() * link
            else:
                mate_pred = torch.zeros_like(prediction)
            dist, value, aligned = self.networks[a].decide(
                features,
                prediction,
                obs[a]["own_needs"][:, 3:6],
                mate_pred,
                link,
                self.fixed.get(a),
            )
            action = dist.mean if deterministic else dist.sample()
            out[a] = Decision(
                action=action,
                log_prob=dist.log_prob(action).sum(-1),
                value=value,
                prediction=prediction,
                mate_prediction=mate_pred,
                aligned=aligned,
                state=state,
            )
        return out

    def state_dict(self) -> dict[str, dict]:
        return {a: net.state_dict() for a, net in self.networks.items()}

    def load_state_dict(self, state: dict[str, dict]) -> None:
        for a, net in self.networks.items():
            net.load_state_dict(state[a])
