"""The Bullet side of the world: one ``p.DIRECT`` client per environment.

Robots are frictionless spheres driven by velocity commands; obstacles and walls are one
few static compound bodies of boxes. Bullet's contact solver keeps every robot out of obstacles,
walls and each other. Gravity is off: ground robots roll at ``z = radius`` and the UAV flies
at a fixed altitude, both held by a vertical velocity term, so an obstacle stops the UAV
exactly when its top reaches the UAV's flight band (``EnvConfig`` keeps obstacle heights out
of that band).

Bullet finds contacts once per physics step, so a robot at full speed may overlap a hazard
by up to one step of travel (``max_speed * physics_dt``: 7 cm for the UAV at the default
50 Hz) before the solver pushes it back out; it then rests at the face.
``tests/test_physics.py`` checks both.
"""

from __future__ import annotations

import weakref

import numpy as np

from needsrl.world.bullet import p
from needsrl.world.config import ROBOTS, UAV, EnvConfig
from needsrl.world.layout import Layout

MAX_COMPOUND = 16
"""Children one Bullet compound shape holds (``createCollisionShapeArray`` drops the rest)."""
REBUILD_EVERY = 32
"""Static-body swaps between two full rebuilds of a client (see ``BulletWorld.build``)."""


def _disconnect(client: int) -> None:
    try:
        p.disconnect(physicsClientId=client)
    except p.error:  # already disconnected (e.g. by pybullet itself)
        pass


class BulletWorld:
    """Bodies of one layout and the three robots in a private Bullet client.

    Each client holds about 28 MB, so a world dropped without :meth:`close` disconnects
    its client when it is garbage-collected (or at interpreter exit).
    """

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.client = p.connect(p.DIRECT)
        # The finaliser holds the client id, not self, so that the world can be collected.
        self._finalizer = weakref.finalize(self, _disconnect, self.client)
        self.robot_ids: dict[str, int] = {}
        self.static_ids: list[int] = []
        self._swaps = 0
        self._altitudes = np.array(
            [config.flight_altitude if a == UAV else config.robot(a).radius for a in ROBOTS]
        )

    def build(
        self, layout: Layout, positions: np.ndarray, wall_thickness: float, rebuild: bool = True
    ) -> None:
        """Set up ``layout`` with robots at ``positions [3, 2]``.

        ``rebuild=True`` resets the whole simulation (bit-reproducible from here on);
        ``False`` swaps only the static body and teleports the robots (4x faster). Bullet
        frees a removed body's memory only in ``resetSimulation``, so every
        ``REBUILD_EVERY``-th swap rebuilds anyway, bounding that memory. Walls are slabs
        ``wall_thickness`` thick outside the arena, as in the cameras' terrain model.
        """
        c = self.client
        self._swaps = 0 if rebuild else self._swaps + 1
        if rebuild or not self.robot_ids or self._swaps >= REBUILD_EVERY:
            self._swaps = 0
            p.resetSimulation(physicsClientId=c)
            p.setGravity(0, 0, 0, physicsClientId=c)
            # One stepSimulation call is one decision step, split by Bullet into substeps.
            p.setPhysicsEngineParameter(
                fixedTimeStep=self.config.decision_dt,
                numSubSteps=self.config.substeps,
                deterministicOverlappingPairs=1,
                physicsClientId=c,
            )
            self.robot_ids = {}
            for i, agent in enumerate(ROBOTS):
                shape = p.createCollisionShape(
                    p.GEOM_SPHERE, radius=self.config.robot(agent).radius, physicsClientId=c
                )
                body = p.createMultiBody(
                    1.0, shape, basePosition=[*positions[i], self._altitudes[i]], physicsClientId=c
                )
                self._frictionless(body)
                self.robot_ids[agent] = body
        else:
            for body in self.static_ids:
                p.removeBody(body, physicsClientId=c)
            for i, agent in enumerate(ROBOTS):
                body = self.robot_ids[agent]
                p.resetBasePositionAndOrientation(
                    body, [*positions[i], self._altitudes[i]], [0, 0, 0, 1], physicsClientId=c
                )
                p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self._build_static(layout, wall_thickness)

    def _build_static(self, layout: Layout, wall_thickness: float) -> None:
        half, wall_h, t = layout.half, self.config.wall_height, wall_thickness / 2
        extents, centres = [], []
        for x, y, hx, hy in [
            (-half - t, 0, t, half + 2 * t),
            (half + t, 0, t, half + 2 * t),
            (0, -half - t, half + 2 * t, t),
            (0, half + t, half + 2 * t, t),
        ]:
            extents.append([hx, hy, wall_h / 2])
            centres.append([x, y, wall_h / 2])
        for x, y, s, h in layout.obstacles:
            extents.append([s / 2, s / 2, h / 2])
            centres.append([x, y, h / 2])
        c = self.client
        self.static_ids = []
        for i in range(0, len(extents), MAX_COMPOUND):
            shape = p.createCollisionShapeArray(
                [p.GEOM_BOX] * len(extents[i : i + MAX_COMPOUND]),
                halfExtents=extents[i : i + MAX_COMPOUND],
                collisionFramePositions=centres[i : i + MAX_COMPOUND],
                physicsClientId=c,
            )
            body = p.createMultiBody(0, shape, physicsClientId=c)
            self._frictionless(body)
            self.static_ids.append(body)

    def _frictionless(self, body: int) -> None:
        # Frictionless, undamped: a free robot moves exactly at its command and slides along
        # an obstacle instead of sticking to it.
        p.changeDynamics(
            body,
            -1,
            lateralFriction=0.0,
            restitution=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=self.client,
        )

    def step(self, velocities: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Drive robots at planar ``velocities [3, 2]`` (m/s) for one decision step.

        ``z [3]`` are the current heights; a vertical term pulls each back to its altitude.
        The command is set once per decision step; inside it, a contact removes the
        component into the obstacle and the robot slides along it. Returns positions ``[3, 3]``.
        """
        c = self.client
        vz = (self._altitudes - z) / self.config.decision_dt
        for i, agent in enumerate(ROBOTS):
            p.resetBaseVelocity(
                self.robot_ids[agent],
                (velocities[i, 0], velocities[i, 1], vz[i]),
                (0.0, 0.0, 0.0),
                physicsClientId=c,
            )
        p.stepSimulation(physicsClientId=c)
        return self.positions()

    def positions(self) -> np.ndarray:
        """Robot positions ``[3, 3]`` in the order of ``ROBOTS``."""
        c = self.client
        return np.array(
            [
                p.getBasePositionAndOrientation(self.robot_ids[a], physicsClientId=c)[0]
                for a in ROBOTS
            ]
        )

    def ray_test(self, starts: np.ndarray, ends: np.ndarray) -> list[tuple]:
        """Bullet ``rayTestBatch`` from ``starts`` to ``ends`` (``[K, 3]``), in batches."""
        out: list[tuple] = []
        limit = p.MAX_RAY_INTERSECTION_BATCH_SIZE - 1
        for i in range(0, len(starts), limit):
            out.extend(
                p.rayTestBatch(
                    starts[i : i + limit].tolist(),
                    ends[i : i + limit].tolist(),
                    physicsClientId=self.client,
                )
            )
        return out

    def close(self) -> None:
        """Disconnect the Bullet client; calling it again does nothing."""
        self._finalizer()  # runs at most once
        self.client = -1
