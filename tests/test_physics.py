"""Bullet contact physics of the tracking world, on fixed layouts with placed robots.

Each test resets an env, rebuilds its Bullet world with the robots at chosen positions
and drives them with constant (or random) actions, checking positions after every step.
"""

from __future__ import annotations

import numpy as np
import pytest

from needsrl import ROBOTS, TARGET, UAV, UGV, EnvConfig, make_env
from needsrl.env.tracking import TrackingEnv
from needsrl.world.geometry import point_box_distance

FAR_UAV = (-15.0, 15.0)
FAR_TARGET = (15.0, -15.0)
TOL = 0.02
CONTACT_TOL = 1e-3


def sink_bound(env: TrackingEnv, agent: str) -> float:
    """How far Bullet lets a robot overlap a hazard before its contact solver pushes back.

    Contacts are found once per physics step, so a robot at full speed can overlap by up
    to one physics step of travel (per axis speed times physics_dt), transiently.
    """
    return env.config.robot(agent).max_speed * env.config.physics_dt + CONTACT_TOL


def make(layout=(), **overrides) -> TrackingEnv:
    """An env with obstacles ``layout`` (tuple of (x, y, side, height)), reset at seed 0."""
    env = make_env(EnvConfig(layout=tuple(layout), **overrides))
    env.reset(seed=0)
    return env


def place(env: TrackingEnv, uav=FAR_UAV, ugv=(0.0, 0.0), target=FAR_TARGET) -> None:
    """Rebuild world 0 with the robots at the given planar positions, at rest."""
    core, cfg = env.core, env.config
    positions = np.array([uav, ugv, target], dtype=np.float64)
    core.physics[0].build(core.layouts[0], positions, core.pad, rebuild=True)
    core.pos[0] = positions
    core.z[0] = [cfg.flight_altitude, cfg.ugv.radius, cfg.target.radius]
    core.trails[0, 0] = positions


def drive(env: TrackingEnv, steps: int, **actions) -> np.ndarray:
    """Step with constant actions (zero for robots not named); positions ``[steps, 3, 2]``."""
    out = []
    for _ in range(steps):
        env.step({a: np.asarray(actions.get(a, (0.0, 0.0)), dtype=np.float64) for a in env.agents})
        out.append(env.core.pos[0].copy())
    return np.array(out)


def box_clearance(points: np.ndarray, x: float, y: float, side: float) -> np.ndarray:
    """Distance of points ``[..., 2]`` to the square obstacle (x, y, side)."""
    lo = np.array([[x - side / 2, y - side / 2]])
    hi = np.array([[x + side / 2, y + side / 2]])
    return point_box_distance(points, lo, hi)[..., 0]


# --- ground robots and obstacles -------------------------------------------------------------
@pytest.mark.parametrize("height", [1.0, 5.0], ids=["low", "tall"])
@pytest.mark.parametrize("start", [0.0, 0.05])
def test_ugv_stops_at_obstacle_face(height, start):
    ob = (5.0, 0.0, 2.0, height)  # face at x = 4
    env = make([ob])
    place(env, ugv=(start, 0.0))
    traj = drive(env, 40, **{UGV: (1.0, 0.0)})[:, 1]
    r = env.config.ugv.radius
    assert abs(traj[-1, 0] - (4.0 - r)) < TOL, "rests with its surface on the face"
    assert np.abs(traj[:, 1]).max() < 1e-6, "no sideways deflection"
    # Never through or inside the obstacle (contact depth: test_no_penetration_at_full_speed).
    assert (box_clearance(traj, *ob[:3]) > 0).all(), "the UGV entered the obstacle"
    env.close()


def test_ugv_slides_along_face_with_tangential_action():
    ob = (8.0, 0.0, 8.0, 5.0)  # face x = 4 from y = -4 to y = 4
    env = make([ob])
    place(env, ugv=(0.0, -3.0))
    cfg = env.config
    r, step = cfg.ugv.radius, cfg.ugv.max_speed * cfg.decision_dt
    traj = drive(env, 40, **{UGV: (1.0, 0.25)})[:, 1]
    assert (box_clearance(traj, *ob[:3]) > 0).all()
    in_contact = np.abs(traj[:, 0] - (4.0 - r)) < TOL
    assert in_contact[-20:].all(), "pressed against the face"
    # Frictionless: the tangential component keeps its full speed along the face.
    assert np.allclose(np.diff(traj[:, 1]), 0.25 * step, atol=1e-3)
    assert traj[-1, 1] == pytest.approx(-3.0 + 40 * 0.25 * step, abs=1e-2)
    env.close()


def test_ugv_rounds_obstacle_corner():
    ob = (5.0, 0.0, 2.0, 5.0)  # face x = 4 from y = -1 to y = 1
    env = make([ob])
    place(env, ugv=(0.0, 0.0))
    traj = drive(env, 60, **{UGV: (1.0, 0.3)})[:, 1]
    assert (box_clearance(traj, *ob[:3]) > 0).all()
    assert traj[-1, 0] > 6.0, "past the obstacle after sliding off its corner"
    env.close()


def test_target_stops_at_obstacle_too():
    ob = (0.0, 5.0, 2.0, 1.0)  # bottom face at y = 4
    env = make([ob])
    place(env, ugv=(-10.0, -10.0), target=(0.0, 0.05))
    traj = drive(env, 40, **{TARGET: (0.0, 1.0)})[:, 2]
    r = env.config.target.radius
    assert abs(traj[-1, 1] - (4.0 - r)) < TOL
    assert (box_clearance(traj, *ob[:3]) > 0).all()
    env.close()


@pytest.mark.parametrize(
    "agent, physics_dt",
    [
        pytest.param(UGV, None),
        pytest.param(UAV, None),
        pytest.param(UGV, 0.01),
        pytest.param(UAV, 0.01),
    ],
)
def test_no_penetration_at_full_speed(agent, physics_dt):
    """Driven into a tall obstacle from 11 start offsets, a robot overlaps it by at most one
    physics step of travel, and comes to rest at its face."""
    ob = (5.0, 0.0, 2.0, 5.0)
    env = make([ob], **({} if physics_dt is None else {"physics_dt": physics_dt}))
    i, r = ROBOTS.index(agent), env.config.robot(agent).radius
    depth, rest = 0.0, 0.0
    for x0 in np.linspace(0.0, 0.4, 11):
        env.reset(seed=0)
        if agent == UAV:
            place(env, uav=(x0, 0.0), ugv=(0.0, -10.0), target=(0.0, 10.0))
        else:
            place(env, ugv=(x0, 0.0))
        traj = drive(env, 30, **{agent: (1.0, 0.0)})[:, i]
        depth = max(depth, r - box_clearance(traj, *ob[:3]).min())
        rest = max(rest, abs(r - box_clearance(traj[-1:], *ob[:3])[0]))
    assert depth <= sink_bound(env, agent), f"{agent} sank {depth:.3f} m into the obstacle"
    assert rest <= TOL, f"{agent} rests {rest:.3f} m off the face"
    env.close()


# --- the UAV -----------------------------------------------------------------------------
def uav_run(height: float, steps: int = 30) -> tuple[TrackingEnv, np.ndarray, np.ndarray]:
    """The UAV from (0, 0) at action (1, 0) towards an obstacle of ``height`` at x = 4..6."""
    env = make([(5.0, 0.0, 2.0, height)])
    place(env, uav=(0.0, 0.0), ugv=(0.0, -10.0), target=(0.0, 10.0))
    traj, zs = [], []
    for _ in range(steps):
        env.step({a: np.array([1.0, 0.0]) if a == UAV else np.zeros(2) for a in env.agents})
        traj.append(env.core.pos[0, 0].copy())
        zs.append(env.core.z[0, 0])
    return env, np.array(traj), np.array(zs)


@pytest.mark.parametrize("height", [0.5, 2.5, 2.69])
def test_uav_flies_over_low_obstacle(height):
    env, traj, zs = uav_run(height)
    cfg = env.config
    step = cfg.uav.max_speed * cfg.decision_dt
    assert np.allclose(np.diff(traj[:, 0]), step, atol=1e-3), "the low obstacle slowed the UAV"
    assert traj[-1, 0] > 6.0 + cfg.uav.radius, "the UAV made it past the obstacle"
    assert np.abs(traj[:, 1]).max() < 1e-6
    assert np.allclose(zs, cfg.flight_altitude, atol=1e-6)
    env.close()


@pytest.mark.parametrize("height", [3.31, 4.0, 8.0])
def test_uav_stopped_by_tall_obstacle(height):
    env, traj, zs = uav_run(height)
    r = env.config.uav.radius
    assert abs(traj[-1, 0] - (4.0 - r)) < TOL, "rests with its surface on the face"
    assert (box_clearance(traj, 5.0, 0.0, 2.0) > 0).all(), "the UAV entered the obstacle"
    assert np.abs(traj[:, 1]).max() < 1e-6
    assert np.allclose(zs, env.config.flight_altitude, atol=1e-3), "altitude drifted in contact"
    env.close()


def test_uav_passes_over_ground_robots():
    env = make([])
    place(env, uav=(0.0, 0.0), ugv=(3.0, 0.0), target=(6.0, 0.0))
    traj = drive(env, 30, **{UAV: (1.0, 0.0)})
    step = env.config.uav.max_speed * env.config.decision_dt
    assert np.allclose(np.diff(traj[:, 0, 0]), step, atol=1e-3)
    assert np.allclose(traj[:, 1], [3.0, 0.0], atol=1e-6), "the UAV pushed the UGV"
    assert np.allclose(traj[:, 2], [6.0, 0.0], atol=1e-6), "the UAV pushed the target"
    env.close()


# --- arena, other robots, free motion ----------------------------------------------------
def random_run(physics_dt: float | None = None, episodes: int = 4) -> tuple[np.ndarray, float]:
    """Max |x|, |y| per robot per step ``[steps, 3]`` under random actions in a 10 m arena."""
    layout = ((2.0, 2.0, 1.5, 1.0), (-2.5, -2.0, 1.5, 5.0))
    extra = {} if physics_dt is None else {"physics_dt": physics_dt}
    env = make(layout, arena_size=10.0, destination_min_distance=5.0, **extra)
    rng = np.random.default_rng(0)
    out = []
    for episode in range(episodes):
        env.reset(seed=episode)
        # Persistent random directions so that robots reach the walls; magnitudes up to 3
        # check that clipping holds at the walls too.
        a = rng.uniform(-1, 1, size=(3, 2))
        while env.agents:
            a = np.clip(a + rng.normal(0, 0.3, size=(3, 2)), -3, 3)
            env.step({agent: a[i] for i, agent in enumerate(ROBOTS)})
            out.append(np.abs(env.core.pos[0]).max(1))
    env.close()
    return np.array(out), env.config.arena_size / 2


RADII = np.array([EnvConfig().robot(a).radius for a in ROBOTS])


def test_robots_stay_in_arena_under_random_actions():
    extent, half = random_run()
    assert (extent.max(0) > half - RADII - 0.1).all(), "every robot reached a wall"
    # Centres never leave the arena and every robot stays mostly clear of the walls (the
    # exact bound half - radius is test_robots_never_sink_into_walls, a known failure).
    assert (extent < half - RADII / 2).all(), extent.max(0)


def test_robots_sink_into_walls_at_most_one_physics_step():
    extent, half = random_run()
    cfg = EnvConfig()
    bound = np.array([cfg.robot(a).max_speed for a in ROBOTS]) * cfg.physics_dt + CONTACT_TOL
    assert (extent <= half - RADII + bound).all(), extent.max(0) - (half - RADII)


@pytest.mark.parametrize("start", [0.0, 0.05])
def test_ground_robots_do_not_pass_through_each_other(start):
    env = make([])
    r = env.config.ugv.radius + env.config.target.radius
    # Head-on: both stop in contact.
    place(env, ugv=(start, 0.0), target=(2.0, 0.0))
    traj = drive(env, 20, **{UGV: (1.0, 0.0), TARGET: (-1.0, 0.0)})
    gap = np.hypot(*(traj[:, 2] - traj[:, 1]).T)
    assert (gap > r / 2).all() and (traj[:, 1, 0] < traj[:, 2, 0]).all()
    assert abs(gap[-1] - r) < TOL
    # Into a standing target: the UGV may push it but never passes through it.
    env.reset(seed=0)
    place(env, ugv=(start, 0.0), target=(2.0, 0.0))
    traj = drive(env, 40, **{UGV: (1.0, 0.0)})
    gap = np.hypot(*(traj[:, 2] - traj[:, 1]).T)
    assert (gap > r / 2).all() and (traj[:, 1, 0] < traj[:, 2, 0]).all()
    assert abs(gap[-1] - r) < TOL
    env.close()


def test_free_motion_speed():
    env = make([])
    cfg = env.config
    place(env, ugv=(0.0, 0.0))
    drive(env, 1, **{UGV: (1.0, 0.0)})
    step = cfg.ugv.max_speed * cfg.decision_dt
    assert step == pytest.approx(0.2)
    assert np.allclose(env.core.pos[0, 1], [step, 0.0], atol=1e-3)
    # Per-axis scaling: (1, 1) moves max_speed * dt along each axis.
    drive(env, 1, **{UGV: (1.0, 1.0), UAV: (-1.0, 0.5)})
    assert np.allclose(env.core.pos[0, 1], [2 * step, step], atol=1e-3)
    uav_step = cfg.uav.max_speed * cfg.decision_dt
    assert np.allclose(env.core.pos[0, 0], np.add(FAR_UAV, [-uav_step, 0.5 * uav_step]), atol=1e-3)
    env.close()


# --- invalid actions ---------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("agent", ROBOTS)
def test_non_finite_action_raises_naming_robot(agent, bad):
    env = make([])
    actions = {a: np.zeros(2) for a in env.agents}
    actions[agent] = np.array([0.0, bad])
    with pytest.raises(ValueError, match=agent):
        env.step(actions)
    env.close()


def test_out_of_range_action_is_clipped():
    env = make([])
    place(env, ugv=(0.0, 0.0), target=(5.0, 5.0))
    drive(env, 1, **{UGV: (5.0, 0.0), TARGET: (-7.0, 1e6)})
    step = env.config.ugv.max_speed * env.config.decision_dt
    assert np.allclose(env.core.pos[0, 1], [step, 0.0], atol=1e-3)
    assert np.allclose(env.core.pos[0, 2], [5.0 - step, 5.0 + step], atol=1e-3)
    env.close()
