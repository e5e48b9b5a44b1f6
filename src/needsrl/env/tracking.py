"""The air-ground tracking world as a PettingZoo ``ParallelEnv`` (a Dec-POMDP).

Agents ``uav_0`` (R_A), ``ugv_0`` (R_G) and ``target_0`` (R_T) act by planar velocity;
each observes a partial one-hot semantic map, vector features and its own ERG needs, and
the team robots exchange maps and needs while within ``comm_range``. Rewards are the ERG
needs (Eqs. 6-7). With a ``target_policy`` the env drives the target and only the team acts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from needsrl.env import spaces as S
from needsrl.env.needs_step import NeedsStep, compute_needs
from needsrl.policies import Policy, make_policy, reset_policy
from needsrl.sensing.maps import TARGET_ROBOT, TEAM_ROBOT, MapSensor, Raster
from needsrl.sensing.visibility import can_see
from needsrl.world.config import ROBOTS, TARGET, TEAM, UAV, UGV, EnvConfig
from needsrl.world.layout import Layout, fixed_layout, random_layout, sample_free_point
from needsrl.world.physics import BulletWorld
from needsrl.world.state import WorldState

_INDEX = {a: i for i, a in enumerate(ROBOTS)}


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
            raise ValueError(f"render_mode: got {render_mode!r}; allowed: None or 'rgb_array'")
        self.render_mode = render_mode
        policy = target_policy if target_policy is not None else config.target_policy
        self._target_policy: Policy | None = None if policy is None else make_policy(policy)
        self.possible_agents = list(TEAM) if self._target_policy else list(ROBOTS)
        self.agents: list[str] = []
        self._sensors = {
            UAV: MapSensor(config.uav, top_down=True),
            UGV: MapSensor(config.ugv, top_down=False),
            TARGET: MapSensor(config.target, top_down=False),
        }
        mates = {UAV: UGV, UGV: UAV, TARGET: None}
        self._obs_spaces = {
            a: S.observation_space(config, a, self._sensors, mates[a]) for a in self.possible_agents
        }
        self._act_spaces = {a: S.action_space() for a in self.possible_agents}
        self._max_speed = np.array([[config.robot(a).max_speed] * 2 for a in ROBOTS])
        self._physics = BulletWorld(config)
        self._rng: np.random.Generator | None = None
        self._layout: Layout | None = None
        self._raster: Raster | None = None
        self._pad = max(r.obs_range for r in (config.uav, config.ugv, config.target)) + 2.0
        self._trail = np.zeros((config.max_steps + 1, len(ROBOTS), 2))
        self._needs: NeedsStep | None = None

    # --- PettingZoo API -------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Dict:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        rng = self._rng
        cfg = self.config
        if cfg.layout is None:
            self._layout = random_layout(cfg, rng)
            self._raster = Raster(self._layout, self._pad)
        elif self._layout is None:
            self._layout = fixed_layout(cfg)
            self._raster = Raster(self._layout, self._pad)
        self._spawn(rng)
        self._physics.build(self._layout, self._pos)
        if self._target_policy is not None:
            reset_policy(self._target_policy, np.random.default_rng(rng.integers(2**63)))
        self.agents = list(self.possible_agents)
        self._step = 0
        self._tracked_steps = 0
        self._contact = np.zeros(len(ROBOTS), bool)
        self._trail[0] = self._pos
        obs, infos = self._observe()
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        commands = np.zeros((len(ROBOTS), 2))
        for agent in self.agents:
            commands[_INDEX[agent]] = self._check_action(agent, actions)
        if self._target_policy is not None:
            commands[_INDEX[TARGET]] = self._check_action(
                TARGET, {TARGET: self._target_policy(self.world_state(), TARGET)}
            )
        self._last_action = commands
        velocity = commands * self._max_speed
        # Ground robots face their direction of motion (their front camera turns with it).
        moving = np.hypot(velocity[:, 0], velocity[:, 1]) > 1e-6
        moving[_INDEX[UAV]] = False
        self._heading = np.where(moving, np.arctan2(velocity[:, 1], velocity[:, 0]), self._heading)
        pos3 = self._physics.step(velocity, self._z)
        self._pos, self._z = pos3[:, :2], pos3[:, 2]
        self._contact = self._physics.in_contact()
        self._step += 1
        self._trail[self._step] = self._pos
        obs, infos = self._observe()
        n = self._needs
        rewards = {a: float(n.rewards[_INDEX[a]]) for a in self.agents}
        if n.tracked:
            self._tracked_steps += 1
        done = self._step >= self.config.max_steps
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        if done:
            success = self._tracked_steps == self._step
            for a in self.agents:
                infos[a]["success"] = success
                infos[a]["tracked_fraction"] = self._tracked_steps / self._step
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from needsrl.render.frame import draw_frame  # Pillow only when rendering

        return draw_frame(self.world_state(), self._trail[: self._step + 1], self._needs.comm_link)

    def close(self) -> None:
        self._physics.close()

    # --- helpers --------------------------------------------------------------------------
    def world_state(self) -> WorldState:
        """The full (privileged) state, for scripted policies and rendering."""
        return WorldState(
            config=self.config,
            layout=self._layout,
            positions={a: self._pos[i].copy() for i, a in enumerate(ROBOTS)},
            headings={a: float(self._heading[i]) for i, a in enumerate(ROBOTS)},
            velocities={a: self._last_action[i] * self._max_speed[i] for i, a in enumerate(ROBOTS)},
            destination=self._destination.copy(),
            step=self._step,
        )

    @property
    def physics(self) -> BulletWorld:
        """The Bullet world (for tests and tools that cast rays against its bodies)."""
        return self._physics

    @property
    def raster(self) -> Raster:
        """The terrain raster of the current layout."""
        return self._raster

    @property
    def sensors(self) -> dict[str, MapSensor]:
        return self._sensors

    def _check_action(self, agent: str, actions: dict[str, Any]) -> np.ndarray:
        if agent not in actions:
            raise ValueError(f"actions: no action for live agent {agent!r}")
        a = np.asarray(actions[agent], dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"actions[{agent!r}]: expected 2 numbers (vx, vy), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"actions[{agent!r}]: NaN or inf in {a.tolist()}; allowed: finite")
        return np.clip(a, -1.0, 1.0)

    def _spawn(self, rng: np.random.Generator) -> None:
        cfg, layout = self.config, self._layout
        margin = cfg.ugv.radius + cfg.collision_distance
        for _ in range(100):
            uav = sample_free_point(layout, rng, margin)
            ugv = sample_free_point(layout, rng, margin, uav, cfg.team_spawn_distance)
            target = sample_free_point(layout, rng, margin, uav, cfg.target_spawn_distance)
            if np.hypot(*(target - ugv)) >= 2 * margin:
                break
        for _ in range(100):
            dest = sample_free_point(layout, rng, margin)
            if np.hypot(*(dest - target)) >= cfg.destination_min_distance:
                break
        self._pos = np.stack([uav, ugv, target])
        self._z = np.array([cfg.flight_altitude, cfg.ugv.radius, cfg.target.radius])
        self._heading = np.array([0.0, *rng.uniform(-np.pi, np.pi, size=2)])
        self._destination = dest
        self._last_action = np.zeros((len(ROBOTS), 2))

    def _observe(self) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        cfg, layout = self.config, self._layout
        p, h = self._pos, self._heading
        iA, iG, iT = _INDEX[UAV], _INDEX[UGV], _INDEX[TARGET]
        uav_sees_t = can_see(layout, cfg.uav, True, p[iA], 0.0, p[iT])
        ugv_sees_t = can_see(layout, cfg.ugv, False, p[iG], h[iG], p[iT])
        target_sees_ugv = can_see(layout, cfg.target, False, p[iT], h[iT], p[iG])
        uav_sees_ugv = can_see(layout, cfg.uav, True, p[iA], 0.0, p[iG])
        n = self._needs = compute_needs(
            cfg, layout, p, self._destination, (uav_sees_t, ugv_sees_t)
        )
        seen = {
            UAV: [(p[iG], TEAM_ROBOT)] * uav_sees_ugv + [(p[iT], TARGET_ROBOT)] * uav_sees_t,
            UGV: [(p[iT], TARGET_ROBOT)] * ugv_sees_t,
            TARGET: [(p[iG], TEAM_ROBOT)] * target_sees_ugv,
        }
        maps = {
            a: self._sensors[a].observe(self._raster, p[_INDEX[a]], h[_INDEX[a]], seen[a])
            for a in self.possible_agents
        }
        own = {a: np.concatenate([n.needs[i], n.shares[i]]).astype(np.float32) for i, a in enumerate(ROBOTS)}
        half = layout.half
        obs: dict[str, dict[str, np.ndarray]] = {}
        for a in self.possible_agents:
            i = _INDEX[a]
            base = [p[i, 0] / half, p[i, 1] / half, *self._last_action[i], np.cos(h[i]), np.sin(h[i])]
            if a == TARGET:
                rel = self._destination - p[i]
                c, s = np.cos(h[i]), np.sin(h[i])
                local = (c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1])
                g = cfg.goal_scale
                extra = [float(target_sees_ugv), local[0] / g, local[1] / g, np.hypot(*rel) / g]
            else:
                sees = uav_sees_t if a == UAV else ugv_sees_t
                extra = [float(sees), np.cos(h[iT]) * sees, np.sin(h[iT]) * sees]
            o = {
                "map": maps[a],
                "vector": np.clip(np.array(base + extra, np.float32), -1e3, 1e3),
                "own_needs": own[a],
            }
            if a != TARGET:
                mate = UGV if a == UAV else UAV
                if n.comm_link:
                    o["comm_map"] = maps[mate]
                    o["comm"] = np.concatenate([[1.0], own[mate]]).astype(np.float32)
                else:
                    o["comm_map"] = np.zeros_like(maps[mate])
                    o["comm"] = np.zeros(len(S.COMM), np.float32)
            obs[a] = o
        infos = self._infos(n)
        return obs, infos

    def _infos(self, n: NeedsStep) -> dict[str, dict[str, Any]]:
        team_shares = n.shares[[_INDEX[UAV], _INDEX[UGV]]].mean(0)
        infos = {}
        for a in self.possible_agents:
            i = _INDEX[a]
            infos[a] = {
                "needs": n.needs[i].copy(),
                "shares": n.shares[i].copy(),
                # The other side's true shares: the label for this robot's need predictor.
                "train_label_other_shares": (
                    team_shares.copy() if a == TARGET else n.shares[_INDEX[TARGET]].copy()
                ),
                "tracked": n.tracked,
                "in_view": n.tracked if a == TARGET else bool(n.in_view[i]),
                "in_contact": bool(self._contact[i]),
                "comm_link": n.comm_link,
                "step": self._step,
            }
        return infos
