"""Typed configuration of the tracking world (paper: "Task Description", Table 1, Eqs. 1-7)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from needsrl.configs import InputError, check, check_finite, check_range, from_dict

UAV, UGV, TARGET = "uav_0", "ugv_0", "target_0"
ROBOTS = (UAV, UGV, TARGET)
TEAM = (UAV, UGV)
TARGET_NEEDS = ("paper", "sensed")
"""How the target's relatedness need is computed (``EnvConfig.target_needs``)."""
TARGET_ZERO_SUM = ("total", "tracking", "none")
"""What the target's reward negates (``EnvConfig.target_zero_sum``)."""
SCENARIOS = ("paper", "occluded")
"""The UAV's sight model (``EnvConfig.scenario``)."""
SCENARIO_PRESETS: dict[str, dict[str, Any]] = {
    # The paper's mix (the EnvConfig defaults), so that selecting paper over an occluded
    # config restores it: 16 blocks of side 1.5-4 m, half of them tall.
    "paper": {"n_obstacles": 16, "obstacle_side": (1.5, 4.0), "tall_fraction": 0.5},
    # A mix in which a target can hide from the UAV, chosen from geometry alone: the share
    # of the free ground within the UAV's 10 m that its camera cannot see, averaged over
    # random layouts and free UAV poses (sensing.check.hidden_share, needsrl bench maps):
    # paper mix 15%, this mix 37% (in-range cells of any kind: 32% -> 52%).
    "occluded": {
        # 36 blocks on a 6 x 6 grid of 6.7 m cells: 18% of the arena covered on average
        # (paper: 8%). The count is the main lever (25 blocks: 27%, 49: 48%); 36 is the
        # middle of what fits (_check_obstacles admits up to 49 blocks of side 4 m in a
        # 40 m arena) and leaves 3.9 m of a cell free on average, never less than the
        # jittered grid's 1.6 m passage between neighbours.
        "n_obstacles": 36,
        # Three quarters tall: a block above the 3 m camera shadows the ground behind it
        # to the edge of the view, whatever its height (so the 4-8 m range stays: taller
        # adds nothing), while a low block of height h hides ground only up to
        # 2.7 / (3 - h) times its far face's distance. Some low blocks stay, which the UAV
        # can fly over and look down behind (36 blocks all tall: 40%, half tall: 34%).
        "tall_fraction": 0.75,
    },
}
"""Fields each scenario sets when it is selected through the config machinery (YAML, CLI
overrides, ``make_env(scenario=...)``) or :meth:`EnvConfig.preset`; explicit values win."""


@dataclass(frozen=True)
class RobotConfig:
    """Physical, sensing and reward settings of one robot."""

    max_speed: float
    """Per-axis speed limit in m/s; actions in [-1, 1] are scaled by it (Table 1)."""
    obs_range: float
    """Observable range D_obs in metres (Table 1: UAV 10, UGV and target 2)."""
    radius: float = 0.3
    """Radius of the robot's Bullet collision sphere in metres."""
    best_distance: float = 1.0
    """Best tracking distance d* to the target in metres (Eq. 3; team robots only)."""
    fov_deg: float = 120.0
    """Horizontal field of view of a front-view camera in degrees (ground robots only)."""
    map_cell: float = 0.25
    """Side of one semantic-map cell in metres."""
    need_weights: tuple[float, float, float] = (1.0, 0.5, 1.0)
    """Reward weights (mu, gamma, epsilon) of existence, relatedness, growth (Eqs. 6-7)."""

    def validate(self, name: str) -> None:
        """Raise InputError naming ``name.field`` for a bad value."""
        check_finite(self, f"{name}.")
        for f in ("max_speed", "obs_range", "radius", "map_cell"):
            v = getattr(self, f)
            check(isinstance(v, (int, float)) and v > 0, f"{name}.{f}", "a number > 0", v)
        check(self.best_distance >= 0, f"{name}.best_distance", "a number >= 0", self.best_distance)
        check(0 < self.fov_deg <= 360, f"{name}.fov_deg", "0 < fov_deg <= 360", self.fov_deg)
        check(
            self.map_cell <= self.obs_range,
            f"{name}.map_cell",
            f"at most obs_range ({self.obs_range})",
            self.map_cell,
        )
        w = self.need_weights
        check(
            isinstance(w, tuple) and len(w) == 3 and all(x > 0 for x in w),
            f"{name}.need_weights",
            "three numbers > 0 (mu, gamma, epsilon; the paper requires them positive)",
            w,
        )

    @property
    def map_half_cells(self) -> int:
        """Cells from the robot to the edge of its view, rounded: range / cell."""
        return max(1, round(self.obs_range / self.map_cell))


def _uav() -> RobotConfig:
    return RobotConfig(max_speed=3.5, obs_range=10.0, best_distance=2.0, map_cell=1.0)


def _ugv() -> RobotConfig:
    # d* = 1.2 m keeps the UGV's surface 0.6 m from the target's, outside D_coll (0.5 m),
    # so tracking at the best distance does not cost an existence need.
    return RobotConfig(max_speed=2.0, obs_range=2.0, best_distance=1.2, map_cell=0.25)


def _target() -> RobotConfig:
    return RobotConfig(max_speed=2.0, obs_range=2.0, map_cell=0.25)


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a tracking world; validated on construction."""

    arena_size: float = 40.0
    """Side of the closed square arena in metres."""
    n_obstacles: int = 16
    """Number of square obstacles, laid out on a jittered grid."""
    obstacle_side: tuple[float, float] = (1.5, 4.0)
    """Range (low, high) of obstacle side lengths in metres."""
    low_obstacle_height: tuple[float, float] = (0.5, 2.5)
    """Height range of obstacles below the UAV's flight band (the UAV flies over them)."""
    tall_obstacle_height: tuple[float, float] = (4.0, 8.0)
    """Height range of obstacles above the UAV's flight band (they stop the UAV too)."""
    tall_fraction: float = 0.5
    """Probability that a random obstacle is tall."""
    layout: tuple[tuple[float, float, float, float], ...] | None = None
    """Fixed obstacles as (x, y, side, height) per obstacle; None draws one per reset seed."""
    wall_height: float = 10.0
    """Height of the arena's walls in metres (taller than any flight altitude)."""
    flight_altitude: float = 3.0
    """The UAV's fixed flight altitude in metres."""
    decision_dt: float = 0.1
    """Seconds per decision step (one env step)."""
    physics_dt: float = 0.02
    """Seconds per Bullet step; must divide decision_dt."""
    max_steps: int = 100
    """Decision steps before truncation (the paper's 100-step test episode)."""
    comm_range: float = 15.0
    """Communication range D_comm of the UAV-UGV link in metres (Table 1)."""
    collision_distance: float = 0.5
    """D_coll (Eq. 1): a hazard whose clearance to the robot's surface is below it counts."""
    safety_distance: float = 1.0
    """d_safety (Eq. 2): distances below it count as d_safety in the relatedness need."""
    goal_scale: float = 30.0
    """Distance in metres at which the target's growth need (Eq. 5, resolved) reaches -1."""
    destination_min_distance: float = 15.0
    """Minimum distance in metres from the target's start to its destination; at most
    arena_size / 2, which a destination can keep from every start: the free area that far
    away is smallest for a start at the centre, and even there the arena's four corners
    remain (16% of a 40 m arena, 5% of a 10 m one, less what obstacles cover)."""
    team_spawn_distance: tuple[float, float] = (1.0, 5.0)
    """Range of the UGV's start distance from the UAV in metres. With target_spawn_distance
    (uniform distances and bearings) it must put the UGV and the target
    2 * (ugv.radius + collision_distance) apart in at least 5% of draws (default: 94%)."""
    target_spawn_distance: tuple[float, float] = (3.0, 6.0)
    """Range of the target's start distance from the UAV in metres (inside the UAV's view).
    The UAV flies above the ground robots, so either range may start at 0."""
    share_floor: float = 0.05
    """Floor added to every weighted deficit before normalising need shares."""
    target_needs: str = "paper"
    """The target's relatedness need N_R_T (Eq. 4): paper (from the team's true distances and views, so it tells the target where the unseen UAV is) or sensed (each pursuer's term from what the target's own camera sees, -1 for one it does not see)."""
    target_zero_sum: str = "total"
    """What the target's reward negates: total (Eq. 7's -r_total, the team's whole reward) or tracking (only the team's growth terms, epsilon_1 N_G_A + epsilon_2 N_G_G, its tracking of the target; the team's existence and relatedness terms, mostly its own hazards and link, stay out, though the target is one of the UGV's hazards) or none (no zero-sum term: the target's own needs alone). tracking and none are measuring options (BENCHMARKS.md, issue 9)."""
    target_knows_pursuers: bool = False
    """Privileged, for measuring only: the target's vector also holds UAV's and UGV's offsets (spaces.PURSUERS_VECTOR), to tell how much its narrow camera limits its evasion (BENCHMARKS.md)."""
    share_sighting: bool = False
    """The link also carries each team robot's sighting of the target: a team robot's vector gains spaces.SHARED_SIGHTING, whether its linked teammate sees the target and the target's offset from this robot by that sighting / (comm_range + the longer obs_range of the two). An extension of the paper's exchange of observations ("complementing observational information"), in world axes as the robot's own sighting; off in every preset (BENCHMARKS.md, issue 9)."""
    target_policy: str | None = None
    """Name of a scripted policy that drives the target inside the env; None: it is an agent."""
    scenario: str = "paper"
    """The UAV's sight: paper (every cell and robot within obs_range is seen) or occluded (line of sight from its camera at flight_altitude; obstacles and walls hide what lies behind them). Given in YAML, CLI overrides or make_env it also applies SCENARIO_PRESETS[scenario] under the explicit fields; EnvConfig(scenario=...) sets the sight only, EnvConfig.preset(name) the whole preset."""
    render_pixels_per_metre: float = 10.0
    """Scale of rgb_array frames."""
    uav: RobotConfig = field(default_factory=_uav)
    """The aerial robot R_A."""
    ugv: RobotConfig = field(default_factory=_ugv)
    """The ground robot R_G."""
    target: RobotConfig = field(default_factory=_target)
    """The target R_T."""

    PRESETS: ClassVar[dict[str, dict[str, dict[str, Any]]]] = {"scenario": SCENARIO_PRESETS}
    """Preset tables by field: ``configs.from_dict`` and ``apply_overrides`` put the preset
    a given value names under the explicitly given fields."""

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> EnvConfig:
        """The scenario ``name`` with its whole preset; ``overrides`` (fields) win over it."""
        return from_dict(cls, {**overrides, "scenario": name})

    @property
    def occluded(self) -> bool:
        """Whether obstacles and walls block the UAV's sight (``scenario == "occluded"``)."""
        return self.scenario == "occluded"

    def __post_init__(self) -> None:
        check_finite(self)
        check(self.arena_size >= 10, "arena_size", "a number >= 10 (metres)", self.arena_size)
        check(
            isinstance(self.n_obstacles, int) and self.n_obstacles >= 0,
            "n_obstacles",
            "an integer >= 0",
            self.n_obstacles,
        )
        check_range("obstacle_side", self.obstacle_side, "side range")
        check(self.obstacle_side[0] > 0, "obstacle_side", "sides > 0", self.obstacle_side)
        check_range("low_obstacle_height", self.low_obstacle_height, "height range")
        check_range("tall_obstacle_height", self.tall_obstacle_height, "height range")
        check(0 <= self.tall_fraction <= 1, "tall_fraction", "0 <= p <= 1", self.tall_fraction)
        for name in ("uav", "ugv", "target"):
            getattr(self, name).validate(name)
        band = (self.flight_altitude - self.uav.radius, self.flight_altitude + self.uav.radius)
        check(
            self.low_obstacle_height[1] < band[0],
            "low_obstacle_height",
            f"a maximum below the UAV's flight band {band} (flight_altitude +- uav.radius)",
            self.low_obstacle_height,
        )
        check(
            self.tall_obstacle_height[0] > band[1],
            "tall_obstacle_height",
            f"a minimum above the UAV's flight band {band}",
            self.tall_obstacle_height,
        )
        check(self.wall_height > band[1], "wall_height", f"above {band[1]}", self.wall_height)
        check(self.decision_dt > 0, "decision_dt", "a number > 0", self.decision_dt)
        check(self.physics_dt > 0, "physics_dt", "a number > 0", self.physics_dt)
        ratio = self.decision_dt / self.physics_dt
        check(
            abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1,
            "physics_dt",
            f"a divisor of decision_dt={self.decision_dt} (e.g. {self.decision_dt / 4:g})",
            self.physics_dt,
        )
        check(
            isinstance(self.max_steps, int) and self.max_steps >= 1,
            "max_steps",
            "an integer >= 1",
            self.max_steps,
        )
        for f in ("comm_range", "collision_distance", "safety_distance", "goal_scale"):
            v = getattr(self, f)
            check(v > 0, f, "a number > 0", v)
        check(self.share_floor > 0, "share_floor", "a number > 0", self.share_floor)
        check_range("team_spawn_distance", self.team_spawn_distance, "distance range")
        check_range("target_spawn_distance", self.target_spawn_distance, "distance range")
        check(
            self.target_spawn_distance[1] <= self.uav.obs_range,
            "target_spawn_distance",
            f"a maximum within the UAV's view (uav.obs_range={self.uav.obs_range})",
            self.target_spawn_distance,
        )
        self._check_spawn_ranges()
        check(
            self.destination_min_distance <= self.arena_size / 2,
            "destination_min_distance",
            f"at most arena_size / 2 = {self.arena_size / 2:g} m (the arena's corners lie "
            "farther than that from every start, even its centre)",
            self.destination_min_distance,
        )
        self._check_obstacles()
        check(
            self.target_needs in TARGET_NEEDS,
            "target_needs",
            f"one of {TARGET_NEEDS}",
            self.target_needs,
        )
        check(
            self.target_zero_sum in TARGET_ZERO_SUM,
            "target_zero_sum",
            f"one of {TARGET_ZERO_SUM}",
            self.target_zero_sum,
        )
        if self.target_policy is not None:
            from needsrl.policies import POLICIES  # local: policies import this module

            check(
                self.target_policy in POLICIES,
                "target_policy",
                f"None or one of {sorted(POLICIES)}",
                self.target_policy,
            )
        check(self.scenario in SCENARIOS, "scenario", f"one of {SCENARIOS}", self.scenario)
        check(
            self.render_pixels_per_metre > 0,
            "render_pixels_per_metre",
            "a number > 0",
            self.render_pixels_per_metre,
        )

    def _check_obstacles(self) -> None:
        if self.layout is not None:
            half = self.arena_size / 2
            for i, ob in enumerate(self.layout):
                check(
                    isinstance(ob, tuple) and len(ob) == 4,
                    f"layout[{i}]",
                    "(x, y, side, height)",
                    ob,
                )
                x, y, side, height = ob
                check(side > 0 and height > 0, f"layout[{i}]", "side > 0 and height > 0", ob)
                check(
                    abs(x) + side / 2 <= half and abs(y) + side / 2 <= half,
                    f"layout[{i}]",
                    f"an obstacle inside the arena [-{half}, {half}]^2",
                    ob,
                )
                band = (
                    self.flight_altitude - self.uav.radius,
                    self.flight_altitude + self.uav.radius,
                )
                check(
                    not band[0] <= height <= band[1],
                    f"layout[{i}]",
                    f"a height outside the UAV's flight band {band}",
                    ob,
                )
            margin = self.ugv.radius + self.collision_distance
            if max_clearance_bound(self.arena_size, self.layout) < margin:
                raise InputError(
                    f"layout: no point of the arena keeps {margin:g} m (ugv.radius + "
                    "collision_distance) from every wall and obstacle, so no robot can start; "
                    "allowed: obstacles that leave free space"
                )
            return
        # The jittered grid gives each obstacle its own cell; the largest side plus the
        # clearance of a ground robot must fit in that cell so that free space stays connected.
        per_row = math.ceil(math.sqrt(self.n_obstacles)) if self.n_obstacles else 1
        cell = self.arena_size / per_row
        need = self.obstacle_side[1] + 2 * (self.ugv.radius + self.collision_distance)
        max_fit = int((self.arena_size // need) ** 2)
        check(
            self.n_obstacles == 0 or cell >= need,
            "n_obstacles",
            f"at most {max_fit} obstacles of side up to {self.obstacle_side[1]} m in a "
            f"{self.arena_size} m arena",
            self.n_obstacles,
        )

    def _check_spawn_ranges(self) -> None:
        gap = 2 * (self.ugv.radius + self.collision_distance)
        share = spawn_apart_share(self.team_spawn_distance, self.target_spawn_distance, gap)
        if share < MIN_APART_SHARE:
            raise InputError(
                f"team_spawn_distance / target_spawn_distance: got {self.team_spawn_distance} "
                f"and {self.target_spawn_distance}, which start the UGV and the target "
                f"{gap:g} m (2 * (ugv.radius + collision_distance)) apart in {share:.1%} of "
                f"draws; allowed: ranges that do so in at least {MIN_APART_SHARE:.0%} "
                "(the defaults (1, 5) and (3, 6): 94%), e.g. a larger maximum of either"
            )

    def robot(self, agent: str) -> RobotConfig:
        """The RobotConfig of an agent id."""
        return {UAV: self.uav, UGV: self.ugv, TARGET: self.target}[agent]

    @property
    def substeps(self) -> int:
        """Bullet steps per decision step."""
        return round(self.decision_dt / self.physics_dt)


MIN_APART_SHARE = 0.05
"""Least share of spawn draws that must start the UGV and target apart: the spawn's 1000
tries then all fail with probability 0.95 ** 1000 = 5e-23 in open space."""


def spawn_apart_share(
    team: tuple[float, float], target: tuple[float, float], gap: float, k: int = 64
) -> float:
    """Share of spawn draws that put the UGV and the target at least ``gap`` apart.

    Both distances from the UAV are uniform in their ranges and the bearings independent
    and uniform, as in the spawn; the bearing is integrated exactly (law of cosines), the
    distances on ``k`` midpoints each.
    """

    def mid(r: tuple[float, float]) -> np.ndarray:
        return r[0] + (np.arange(k) + 0.5) / k * (r[1] - r[0])

    a, b = np.meshgrid(mid(team), mid(target), indexing="ij")
    prod = 2 * a * b
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_max = (a * a + b * b - gap * gap) / prod  # apart iff cos(bearing gap) <= this
    apart = np.where(
        prod > 0, 1 - np.arccos(np.clip(cos_max, -1, 1)) / np.pi, np.maximum(a, b) >= gap
    )
    return float(apart.mean())


def max_clearance_bound(arena_size: float, obstacles: tuple, n: int = 161) -> float:
    """An upper bound on the clearance to walls and obstacles of any point of the arena.

    Clearance is 1-Lipschitz and every point lies within ``h / sqrt(2)`` of a grid point
    (spacing ``h``), so the grid's largest clearance plus that is an upper bound: a layout
    below the spawn clearance surely has no free start (a bound, so never a false refusal).
    """
    half = arena_size / 2
    c = np.linspace(-half, half, n)
    edge = half - np.abs(c)
    best = np.minimum(edge[:, None], edge[None, :])
    boxes = np.asarray(obstacles, dtype=np.float64).reshape(-1, 4)
    for k in range(0, len(boxes), 64):  # chunks bound the [n, n, 64] array at 13 MB
        x, y, s = boxes[k : k + 64, 0], boxes[k : k + 64, 1], boxes[k : k + 64, 2] / 2
        gx = np.maximum(np.abs(c[:, None] - x) - s, 0.0)
        gy = np.maximum(np.abs(c[:, None] - y) - s, 0.0)
        squared = ((gx * gx)[:, None, :] + (gy * gy)[None, :, :]).min(-1)
        best = np.minimum(best, np.sqrt(squared))
    return float(best.max() + (c[1] - c[0]) / math.sqrt(2))
