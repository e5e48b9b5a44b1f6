"""An opponent pool of frozen past networks for both sides (fictitious self-play).

With ``pool_fraction > 0`` the run keeps snapshots of all three networks (the initial ones,
then one every ``pool_every`` updates, the newest ``pool_size`` kept). In the past-target
worlds the learning team plays a frozen past target; in the past-team worlds the learning
target plays a frozen past UAV and UGV (with their same-step exchange). Each side draws one
snapshot per update from a generator seeded by the run's seed and the update, so a run is
deterministic and a resume (whose checkpoint holds the snapshots) replays the same draws.
Updates end on episode boundaries, so every episode meets a single snapshot.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from needsrl.agents.networks import LSTMState
from needsrl.agents.runtime import NeedsAgents
from needsrl.world.config import TARGET, TEAM

Obs = dict[str, dict[str, torch.Tensor]]


class OpponentPool:
    """Frozen copies of each side and the snapshots they are loaded from."""

    def __init__(
        self,
        spaces: dict[str, Any],
        configs: dict[str, Any],
        past_team_worlds: np.ndarray,
        past_target_worlds: np.ndarray,
        size: int,
        seed: int,
    ) -> None:
        """``spaces`` and ``configs`` by agent id: those of the learners; the worlds
        ``[W]`` where a past team and a past target play."""
        self.sides = {  # side name -> (frozen networks, the worlds where they play)
            "team": (NeedsAgents(spaces, configs, list(TEAM)), past_team_worlds),
            "target": (NeedsAgents(spaces, configs, [TARGET]), past_target_worlds),
        }
        for frozen, _ in self.sides.values():
            for net in frozen.networks.values():
                net.requires_grad_(False)
        self.size, self.seed = size, seed
        self.snapshots: list[dict[str, dict[str, torch.Tensor]]] = []
        self.chosen: dict[str, int] = {}
        self.states: dict[str, dict[str, LSTMState]] = {}

    def add(self, learners: NeedsAgents) -> None:
        """Keep a copy of the learners' current weights (the oldest beyond ``size`` goes)."""
        snap = {
            a: {k: v.detach().clone() for k, v in net.state_dict().items()}
            for a, net in learners.networks.items()
        }
        self.snapshots = (self.snapshots + [snap])[-self.size :]

    def choose(self, update: int) -> None:
        """Draw each side's snapshot for this update and reset its LSTM states."""
        rng = np.random.default_rng([self.seed, update, 7])
        for side, (frozen, worlds) in self.sides.items():
            k = int(rng.integers(len(self.snapshots)))
            self.chosen[side] = k
            for a, net in frozen.networks.items():
                net.load_state_dict(self.snapshots[k][a])
            self.states[side] = frozen.initial_states(len(worlds))

    def act(self, obs: Obs, starts: torch.Tensor) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per agent ``(worlds, actions [W, 2])``: the frozen side's mean actions."""
        out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for side, (frozen, worlds) in self.sides.items():
            if not len(worlds):
                continue
            index = torch.as_tensor(worlds)
            sub = {a: {k: v[index] for k, v in obs[a].items()} for a in frozen.agents}
            with torch.inference_mode():
                dec = frozen.act(sub, self.states[side], starts[index], deterministic=True)
            self.states[side] = {a: d.state for a, d in dec.items()}
            out.update({a: (worlds, d.action.numpy()) for a, d in dec.items()})
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"snapshots": self.snapshots}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.snapshots = list(state["snapshots"])
