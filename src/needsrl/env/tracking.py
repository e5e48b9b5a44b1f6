"""The air-ground tracking world as a PettingZoo ``ParallelEnv`` (a Dec-POMDP).

Agents ``uav_0`` (R_A), ``ugv_0`` (R_G) and ``target_0`` (R_T) act by planar velocity;
each observes a partial one-hot semantic map, vector features and its own ERG needs, and
the team robots exchange maps and needs while within ``comm_range``. Rewards are the ERG
needs (Eqs. 6-7). With a ``target_policy`` the env drives the target and only the team acts.
Episodes end by truncation at ``max_steps``; collisions are penalised (Eq. 1), not terminal.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from needsrl.configs import InputError
from needsrl.env import global_state as G
from needsrl.env import spaces as S
from needsrl.env.core import Batch, TrackingCore, check_actions
from needsrl.policies import Policy
from needsrl.world.config import TARGET, UAV, UGV, EnvConfig
from needsrl.world.state import WorldState


class TrackingEnv(ParallelEnv):
    """UAV + UGV track an evading target among square obstacles, on Bullet Physics."""

    metadata = {"name": "needsrl_tracking_v0", "render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | None = None,
        render_mode: str | None = None,
        target_policy: str | Policy | None = None,
    ) -> None:
        self.config = config = config or EnvConfig()
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: got {render_mode!r}; allowed: None or 'rgb_array'")
        self.render_mode = render_mode
        self.core = TrackingCore(config, 1, target_policy)
        self.possible_agents = list(self.core.agents)
        self.agents: list[str] = []
        mates = {UAV: UGV, UGV: UAV, TARGET: None}
        self._obs_spaces = {
            a: S.observation_space(config, a, self.core.sensors, mates[a])
            for a in self.possible_agents
        }
        self._act_spaces = {a: S.action_space() for a in self.possible_agents}
        self.state_space = G.state_space(config)
        """The global state's space (PettingZoo's optional ``state``; privileged)."""
        self._last: Batch | None = None

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        self.core.reset(0, seed)
        self._last = batch = self.core.observe()
        self.agents = list(self.possible_agents)
        return self._unbatch_obs(batch), self._unbatch_infos(batch)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        self._last = batch = self.core.step(check_actions(actions, self.agents, 1))
        obs, infos = self._unbatch_obs(batch), self._unbatch_infos(batch)
        rewards = {a: float(batch.rewards[a][0]) for a in self.agents}
        done = bool(batch.done[0])
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._last is None:
            return None
        from needsrl.render.frame import draw_frame  # Pillow only when rendering

        steps = int(self.core.steps[0])
        link = bool(self._last.infos[self.possible_agents[0]]["comm_link"][0])
        return draw_frame(self.world_state(), self.core.trails[0, : steps + 1], link)

    def close(self) -> None:
        self.core.close()

    def state(self) -> np.ndarray:
        """The global state (``needsrl.env.global_state``): every robot's pose and velocity,
        the destination, the step and the layout. Privileged: for centralised critics."""
        return G.global_states(self.core)[0]

    def world_state(self) -> WorldState:
        """The full (privileged) state, for scripted policies and rendering."""
        return self.core.world_state(0)

    def _unbatch_obs(self, batch: Batch) -> dict[str, dict[str, np.ndarray]]:
        return {a: {k: v[0] for k, v in o.items()} for a, o in batch.obs.items()}

    def _unbatch_infos(self, batch: Batch) -> dict[str, dict[str, Any]]:
        out = {}
        for a, info in batch.infos.items():
            out[a] = {k: (v[0].item() if v.ndim == 1 else v[0].copy()) for k, v in info.items()}
        return out
