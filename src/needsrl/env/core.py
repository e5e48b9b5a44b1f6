"""B tracking worlds stepped together: Bullet per world, NumPy batched over worlds.

The PettingZoo env is this core with ``B = 1``; the in-process vector env is the core with
``B = N``. All geometry (distances, line of sight, needs, vectors) runs as one set of
array operations over the batch; only Bullet calls and the per-world map stamping loop.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from needsrl.configs import InputError
from needsrl.env import spaces as S
from needsrl.env.needs_step import NeedsModel, NeedsStep
from needsrl.env.spaces import make_sensors
from needsrl.policies import Policy, make_policy, reset_policy
from needsrl.sensing.maps import (
    TARGET_ROBOT,
    TEAM_ROBOT,
    one_hot,
    terrain_boxes,
    terrain_heights,
)
from needsrl.world.config import ROBOTS, TARGET, TEAM, UAV, UGV, EnvConfig
from needsrl.world.geometry import point_box_distance, segment_hits_box, sight_blocked
from needsrl.world.layout import Layout, fixed_layout, random_layout
from needsrl.world.physics import BulletWorld
from needsrl.world.spawn import sample_starts
from needsrl.world.state import WorldState

iA, iG, iT = (ROBOTS.index(a) for a in (UAV, UGV, TARGET))


def acting_robots(config: EnvConfig, target_policy: str | Policy | None) -> list[str]:
    """The agents: the team alone when a scripted policy drives the target, else all three."""
    driven = target_policy is not None or config.target_policy is not None
    return list(TEAM) if driven else list(ROBOTS)


@dataclass
class Batch:
    """What one reset or step returns for all worlds, keyed by agent id."""

    obs: dict[str, dict[str, np.ndarray]]
    """Per agent, each observation key stacked over worlds: ``[B, ...]``."""
    rewards: dict[str, np.ndarray]
    """Per agent ``[B]`` float rewards."""
    infos: dict[str, dict[str, np.ndarray]]
    """Per agent, each info key stacked over worlds: ``[B, ...]``."""
    done: np.ndarray
    """``[B]`` bool: the episode reached ``max_steps`` (truncation) at this step."""


class TrackingCore:
    """State and dynamics of ``num_envs`` tracking worlds."""

    def __init__(
        self, config: EnvConfig, num_envs: int = 1, target_policy: str | Policy | None = None
    ) -> None:
        self.config = cfg = config
        self.num_envs = num_envs
        policy = target_policy if target_policy is not None else cfg.target_policy
        # One policy per world: policies keep per-episode state (cost fields, a side, a
        # random stream) that one instance shared by worlds would mix. A name or a class
        # builds a fresh instance per world; a callable instance plays world 0 itself and
        # deep copies of it (taken now) the others; a plain function is shared (stateless).
        self.policies: list[Policy] | None = None
        if policy is not None:
            self.policies = [make_policy(policy, fresh=b > 0) for b in range(num_envs)]
        self.agents = acting_robots(cfg, target_policy)
        self.sensors = make_sensors(cfg)
        self.reach = np.array([self.sensors[a].reach for a in ROBOTS])
        self.pad = max(r.obs_range for r in (cfg.uav, cfg.ugv, cfg.target)) + 2.0
        self.needs_model = NeedsModel(cfg)
        self.max_speed = np.array([[cfg.robot(a).max_speed] * 2 for a in ROBOTS])
        self.physics = [BulletWorld(cfg) for _ in range(num_envs)]
        self.rngs: list[np.random.Generator | None] = [None] * num_envs
        self.episode_starts: list[dict | None] = [None] * num_envs
        self.layouts: list[Layout | None] = [None] * num_envs
        self.n_obstacles = S.n_obstacles(cfg)
        n_boxes = self.n_obstacles + 4  # the obstacles, then the four wall slabs
        b = num_envs
        self.lo, self.hi = np.zeros((b, n_boxes, 2)), np.zeros((b, n_boxes, 2))
        self.box_codes = np.zeros((b, n_boxes), np.uint8)
        self.heights = np.zeros((b, n_boxes))  # box tops, for the occluded UAV's sight
        self.hits = np.ones((b, 3, n_boxes), bool)
        self.pos = np.zeros((b, 3, 2))
        self.z = np.zeros((b, 3))
        self.heading = np.zeros((b, 3))
        self.last_action = np.zeros((b, 3, 2))
        self.destination = np.zeros((b, 2))
        self.steps = np.zeros(b, np.int64)
        self.tracked_steps = np.zeros(b, np.int64)
        # What the team saw at the last observe(): each team robot's sight of the target, and
        # whether the two could share it (for scripted teams limited to the team's sight).
        self.team_sees = np.zeros((b, 2), bool)
        self.comm_link = np.zeros(b, bool)
        self.trails = np.zeros((b, cfg.max_steps + 1, 3, 2))
        self.last_needs: NeedsStep | None = None  # set by every observe()

    # --- episodes -------------------------------------------------------------------------
    def reset(self, index: int, seed: int | None = None) -> None:
        """Start a new episode in world ``index``; a seed restarts its random stream."""
        cfg = self.config
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise InputError(f"seed: got {seed!r}; allowed: None or an integer >= 0")
        if seed is not None or self.rngs[index] is None:
            self.rngs[index] = np.random.default_rng(seed)
        rng = self.rngs[index]
        # The random state this episode starts from: replaying it rebuilds the episode exactly.
        self.episode_starts[index] = copy.deepcopy(rng.bit_generator.state)
        if cfg.layout is None or self.layouts[index] is None:
            layout = random_layout(cfg, rng) if cfg.layout is None else fixed_layout(cfg)
            self.layouts[index] = layout
            lo, hi, codes = terrain_boxes(layout, self.pad)
            self.lo[index], self.hi[index], self.box_codes[index] = lo, hi, codes
            self.heights[index] = terrain_heights(layout, cfg.wall_height)
            self.hits[index, 0] = np.append(layout.tall, [True] * 4)
        layout = self.layouts[index]
        self._spawn(index, layout, rng)
        self.physics[index].build(layout, self.pos[index], self.pad, rebuild=seed is not None)
        if self.policies is not None:
            reset_policy(self.policies[index], np.random.default_rng(rng.integers(2**63)))
        self.steps[index] = 0
        self.tracked_steps[index] = 0
        self.trails[index, 0] = self.pos[index]

    def replay_episode_start(self, index: int, state: dict) -> None:
        """Restart world ``index``'s current episode from a saved ``episode_starts`` state."""
        rng = np.random.default_rng()
        rng.bit_generator.state = copy.deepcopy(state)
        self.rngs[index] = rng
        self.reset(index)

    def _spawn(self, b: int, layout: Layout, rng: np.random.Generator) -> None:
        """Start poses and destination of world ``b`` (``world.spawn.sample_starts``)."""
        cfg = self.config
        self.pos[b], self.destination[b] = sample_starts(
            cfg, layout, rng, lambda uav, target: self._start_seen(b, uav, target)
        )
        self.z[b] = [cfg.flight_altitude, cfg.ugv.radius, cfg.target.radius]
        self.heading[b] = [0.0, *rng.uniform(-np.pi, np.pi, size=2)]
        self.last_action[b] = 0.0

    def _start_seen(self, b: int, uav: np.ndarray, target: np.ndarray) -> bool:
        """Whether the UAV's camera at ``uav`` sees a target at ``target`` in world ``b``."""
        cfg = self.config
        if not cfg.occluded:
            return True
        eye = np.array([*uav, cfg.flight_altitude])
        point = np.array([*target, cfg.target.radius])
        return not bool(sight_blocked(eye, point, self.lo[b], self.hi[b], self.heights[b]))

    def step(self, actions: np.ndarray) -> Batch:
        """Advance every world by one decision step; ``actions [B, 3, 2]`` in [-1, 1].

        The target's row is ignored when a scripted policy drives it.
        """
        actions = np.clip(actions, -1.0, 1.0)
        if self.policies is not None:
            for b, policy in enumerate(self.policies):
                a = np.asarray(policy(self.world_state(b), TARGET), dtype=np.float64)
                if a.shape != (2,) or not np.isfinite(a).all():
                    raise InputError(f"target_policy returned {a!r}; expected 2 finite numbers")
                actions[b, iT] = np.clip(a, -1.0, 1.0)
        self.last_action = actions
        velocity = actions * self.max_speed
        # Ground robots face their direction of motion (their front camera turns with it).
        moving = np.hypot(velocity[..., 0], velocity[..., 1]) > 1e-6
        moving[:, iA] = False
        self.heading = np.where(
            moving, np.arctan2(velocity[..., 1], velocity[..., 0]), self.heading
        )
        for b, world in enumerate(self.physics):
            pos3 = world.step(velocity[b], self.z[b])
            self.pos[b], self.z[b] = pos3[:, :2], pos3[:, 2]
        self.steps += 1
        self.trails[np.arange(self.num_envs), np.minimum(self.steps, self.config.max_steps)] = (
            self.pos
        )
        batch = self.observe()
        self.tracked_steps += batch.infos[self.agents[0]]["tracked"]
        batch.done = self.steps >= self.config.max_steps
        self._outcome(batch.infos)  # the counters moved after observe() read them
        return batch

    def _outcome(self, infos: dict[str, dict[str, np.ndarray]]) -> None:
        """The episode's outcome so far, in every step's infos (so that a wrapper can size
        its specs from reset's): ``success`` (tracked at every step so far; at the final
        step, the episode's success), ``tracked_fraction`` (the running share of steps
        tracked) and ``final_step`` (this step ended the episode)."""
        success = self.tracked_steps == self.steps
        fraction = self.tracked_steps / np.maximum(self.steps, 1)
        final = self.steps >= self.config.max_steps
        for info in infos.values():
            info["success"] = success.copy()
            info["tracked_fraction"] = fraction.copy()
            info["final_step"] = final.copy()

    # --- observation ----------------------------------------------------------------------
    def _front_sees(self, i: int, j: int) -> np.ndarray:
        """``[B]`` bool: ground robot ``i`` sees ground robot ``j`` (range, FOV, no occluder)."""
        robot = self.config.robot(ROBOTS[i])
        p, q = self.pos[:, i], self.pos[:, j]
        d = q - p
        dist = np.hypot(d[:, 0], d[:, 1])
        bearing = (np.arctan2(d[:, 1], d[:, 0]) - self.heading[:, i] + np.pi) % (2 * np.pi) - np.pi
        ok = (dist <= robot.obs_range) & (
            (np.abs(bearing) <= math.radians(robot.fov_deg) / 2) | (dist < 1e-9)
        )
        if self.n_obstacles and ok.any():
            n = self.n_obstacles
            ok &= ~segment_hits_box(p, q, self.lo[:, :n], self.hi[:, :n]).any(-1)
        return ok

    def _uav_sight_blocked(self) -> np.ndarray:
        """``[B, 2]`` bool: a box blocks the line from the UAV's camera (x, y, flight_altitude)
        to the centre (x, y, radius) of the target, the UGV (the occluded scenario)."""
        cfg, b = self.config, self.num_envs
        eyes = np.append(self.pos[:, [iA, iA]], np.full((b, 2, 1), cfg.flight_altitude), 2)
        z = np.broadcast_to([[cfg.target.radius], [cfg.ugv.radius]], (b, 2, 1))
        robots = np.append(self.pos[:, [iT, iG]], z, 2)
        lo, hi, tops = self.lo[:, None], self.hi[:, None], self.heights[:, None]
        return sight_blocked(eyes, robots, lo, hi, tops)

    def observe(self) -> Batch:
        """Observations, rewards and infos of the current state of every world."""
        cfg, p, h = self.config, self.pos, self.heading
        box_d = point_box_distance(p, self.lo[:, None], self.hi[:, None])  # [B, 3, M]
        near = box_d <= self.reach[None, :, None]
        d = p[:, :2] - p[:, 2:3]
        to_target = np.hypot(d[..., 0], d[..., 1])  # [B, 2]
        team_d = np.hypot(*(p[:, iA] - p[:, iG]).T)  # [B]
        uav_sees = np.stack([to_target[:, 0], team_d], 1) <= cfg.uav.obs_range  # target, UGV
        if cfg.occluded:
            uav_sees &= ~self._uav_sight_blocked()
        ugv_sees_t = self._front_sees(iG, iT)
        target_sees_ugv = self._front_sees(iT, iG)
        in_view = np.stack([uav_sees[:, 0], ugv_sees_t], 1)
        dest_d = np.hypot(*(self.destination - p[:, iT]).T)
        # The target's camera looks ahead at ground level: it never sees the UAV overhead.
        target_sees = np.stack([np.zeros_like(target_sees_ugv), target_sees_ugv], 1)
        n = self.needs_model(
            self.needs_model.clearances(box_d, self.hits, p),
            team_d,
            to_target,
            in_view,
            dest_d,
            target_sees,
        )
        comm_link = team_d < cfg.comm_range
        tracked = in_view.any(1)
        self.team_sees, self.comm_link = in_view.copy(), comm_link.copy()
        # Ground cameras look ahead at ground level, so they never see the UAV overhead.
        seen = {
            UAV: [(iG, TEAM_ROBOT, uav_sees[:, 1]), (iT, TARGET_ROBOT, uav_sees[:, 0])],
            UGV: [(iT, TARGET_ROBOT, ugv_sees_t)],
            TARGET: [(iG, TEAM_ROBOT, target_sees_ugv)],
        }
        maps = {a: self._maps(a, near[:, ROBOTS.index(a)], seen[a]) for a in self.agents}
        own = np.concatenate([n.needs, n.shares], axis=2).astype(np.float32)  # [B, 3, 6]
        half = self.layouts[0].half
        cos_h, sin_h = np.cos(h), np.sin(h)
        base = np.concatenate(
            [p / half, self.last_action, cos_h[..., None], sin_h[..., None]], axis=2
        )  # [B, 3, 6]
        obs: dict[str, dict[str, np.ndarray]] = {}
        for a in self.agents:
            i, mate = ROBOTS.index(a), S.MATES[a]  # the target has no mate
            # Offsets are in world axes, the frame of the velocity action (the ground robots'
            # cameras turn with their motion; a goal in that turning frame would make "go
            # there" a rotation that the policy must learn from the heading).
            if a == TARGET:
                rel = self.destination - p[:, iT]
                extra = np.stack(
                    [target_sees_ugv, rel[:, 0], rel[:, 1], np.hypot(rel[:, 0], rel[:, 1])], 1
                )
                extra[:, 1:] /= cfg.goal_scale
                if cfg.target_knows_pursuers:  # privileged: a bound on evasion, not the paper
                    team = (p[:, :2] - p[:, iT : iT + 1]).reshape(-1, 4) / cfg.comm_range
                    extra = np.concatenate([extra, np.clip(team, -1.0, 1.0)], 1)
            else:
                sees = in_view[:, i].astype(np.float64)
                # Where the target is: its exact offset (not the map cell's), zeros out of view.
                rel = (p[:, iT] - p[:, i]) * (sees / cfg.robot(a).obs_range)[:, None]
                extra = np.stack(
                    [sees, cos_h[:, iT] * sees, sin_h[:, iT] * sees, rel[:, 0], rel[:, 1]], 1
                )
                if cfg.share_sighting:  # the teammate's sighting, over the link
                    told = (in_view[:, ROBOTS.index(mate)] & comm_link).astype(np.float64)
                    reach = cfg.comm_range + max(cfg.uav.obs_range, cfg.ugv.obs_range)
                    shared = (p[:, iT] - p[:, i]) * (told / reach)[:, None]
                    extra = np.concatenate([extra, told[:, None], shared], 1)
            o = {
                "map": maps[a],
                "vector": np.concatenate([base[:, i], extra], 1).astype(np.float32),
                "own_needs": own[:, i],
            }
            if mate is not None:
                link = comm_link.astype(np.float32)
                o["comm_map"] = maps[mate] * comm_link[:, None, None, None].astype(np.uint8)
                j = ROBOTS.index(mate)
                pose = np.stack(
                    [*((p[:, j] - p[:, i]) / cfg.comm_range).T, cos_h[:, j], sin_h[:, j]], 1
                )
                o["comm"] = np.concatenate([link[:, None], own[:, j], pose], 1).astype(np.float32)
                o["comm"] *= link[:, None]
            obs[a] = o
        team_shares = n.shares[:, :2].mean(1)
        infos = {}
        for a in self.agents:
            i = ROBOTS.index(a)
            infos[a] = {
                "needs": n.needs[:, i],
                "shares": n.shares[:, i],
                # The other side's true shares: the training label of this robot's predictor.
                "train_label_other_shares": team_shares if a == TARGET else n.shares[:, iT],
                "tracked": tracked,
                "in_view": tracked if a == TARGET else in_view[:, i],
                "in_contact": n.in_contact[:, i],
                "comm_link": comm_link,
                "step": self.steps.copy(),
            }
        self._outcome(infos)
        rewards = {a: n.rewards[:, ROBOTS.index(a)] for a in self.agents}
        self.last_needs = n  # every robot's, agent or not (rendering reads the target's)
        return Batch(obs, rewards, infos, np.zeros(self.num_envs, bool))

    def _maps(
        self, agent: str, near: np.ndarray, seen: list[tuple[int, int, np.ndarray]]
    ) -> np.ndarray:
        """One-hot maps ``[B, C, H, W]`` of ``agent``; ``near [B, M]`` boxes in its reach."""
        sensor, i = self.sensors[agent], ROBOTS.index(agent)
        p, h = self.pos[:, i], self.heading[:, i]
        codes = sensor.terrain_batch(self.lo, self.hi, self.box_codes, near, p, h, self.heights)
        for j, channel, visible in seen:
            for b in np.flatnonzero(visible):
                rc = sensor.cell_of(p[b], h[b], self.pos[b, j])
                if rc is not None:
                    codes[b][rc] = channel
        return one_hot(codes)

    # --- views ----------------------------------------------------------------------------
    def world_state(self, b: int) -> WorldState:
        """The full (privileged) state of world ``b``, for scripted policies and rendering."""
        return WorldState(
            config=self.config,
            layout=self.layouts[b],
            positions={a: self.pos[b, i].copy() for i, a in enumerate(ROBOTS)},
            headings={a: float(self.heading[b, i]) for i, a in enumerate(ROBOTS)},
            velocities={
                a: self.last_action[b, i] * self.max_speed[i] for i, a in enumerate(ROBOTS)
            },
            destination=self.destination[b].copy(),
            step=int(self.steps[b]),
            sees_target={a: bool(self.team_sees[b, i]) for i, a in enumerate(TEAM)},
            comm_link=bool(self.comm_link[b]),
        )

    def close(self) -> None:
        for world in self.physics:
            world.close()


def check_actions(actions: dict[str, Any], agents: list[str], num_envs: int) -> np.ndarray:
    """Per-agent actions ``[B, 2]`` (or ``[2]`` when B = 1) -> ``[B, 3, 2]``, validated."""
    out = np.zeros((num_envs, 3, 2))
    # Exact shapes only: reshaping any 2N numbers took a transposed (2, N) array silently.
    allowed = f"({num_envs}, 2)" + (" or (2,)" if num_envs == 1 else "")
    for agent in agents:
        if agent not in actions:
            raise InputError(f"actions: no action for live agent {agent!r}")
        a = np.asarray(actions[agent], dtype=np.float64)
        if a.shape != (num_envs, 2) and not (num_envs == 1 and a.shape == (2,)):
            raise InputError(
                f"actions[{agent!r}]: got shape {a.shape}; allowed: shape {allowed}, "
                "one (vx, vy) row per world"
            )
        a = a.reshape(num_envs, 2)
        if not np.isfinite(a).all():
            raise InputError(f"actions[{agent!r}]: NaN or inf in {a.tolist()}; allowed: finite")
        out[:, ROBOTS.index(agent)] = a
    return out
