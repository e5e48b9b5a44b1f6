"""The Bullet side of the world: one ``p.DIRECT`` client per environment.

Robots are frictionless spheres driven by velocity commands, obstacles and walls are static
boxes; Bullet's contact solver keeps every robot out of obstacles, walls and each other.
Gravity is off: ground robots roll at ``z = radius`` and the UAV flies at a fixed altitude,
both held by a vertical velocity term, so an obstacle stops the UAV exactly when its top
reaches the UAV's flight band (``EnvConfig`` keeps obstacle heights out of that band).
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from needsrl.world.config import ROBOTS, UAV, EnvConfig
from needsrl.world.layout import Layout


class BulletWorld:
    """Bodies of one layout and the three robots in a private Bullet client."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.client = p.connect(p.DIRECT)
        self.robot_ids: dict[str, int] = {}
        self.obstacle_ids: list[int] = []
        self.wall_ids: list[int] = []
        self._z = np.array([self._altitude(a) for a in ROBOTS])

    def _altitude(self, agent: str) -> float:
        return self.config.flight_altitude if agent == UAV else self.config.robot(agent).radius

    def build(self, layout: Layout, positions: np.ndarray) -> None:
        """Rebuild the simulation for ``layout`` with robots at ``positions [3, 2]``."""
        c = self.client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, 0, physicsClientId=c)
        p.setTimeStep(self.config.physics_dt, physicsClientId=c)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        half, wall_h = layout.half, self.config.wall_height
        t = 0.5  # wall thickness
        self.wall_ids = [
            self._box([x, y, wall_h / 2], [hx, hy, wall_h / 2])
            for x, y, hx, hy in [
                (-half - t, 0, t, half + 2 * t),
                (half + t, 0, t, half + 2 * t),
                (0, -half - t, half + 2 * t, t),
                (0, half + t, half + 2 * t, t),
            ]
        ]
        self.obstacle_ids = [
            self._box([x, y, h / 2], [s / 2, s / 2, h / 2]) for x, y, s, h in layout.obstacles
        ]
        self.robot_ids = {}
        for i, agent in enumerate(ROBOTS):
            shape = p.createCollisionShape(
                p.GEOM_SPHERE, radius=self.config.robot(agent).radius, physicsClientId=c
            )
            body = p.createMultiBody(
                1.0,
                shape,
                basePosition=[positions[i, 0], positions[i, 1], self._z[i]],
                physicsClientId=c,
            )
            self._frictionless(body)
            self.robot_ids[agent] = body

    def _box(self, centre: list[float], half_extents: list[float]) -> int:
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=half_extents, physicsClientId=self.client
        )
        body = p.createMultiBody(0, shape, basePosition=centre, physicsClientId=self.client)
        self._frictionless(body)
        return body

    def _frictionless(self, body: int) -> None:
        # Frictionless contacts let a robot slide along an obstacle instead of sticking to it.
        p.changeDynamics(
            body, -1, lateralFriction=0.0, restitution=0.0, physicsClientId=self.client
        )

    def step(self, velocities: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Drive robots at planar ``velocities [3, 2]`` for one decision step.

        ``z [3]`` are the current heights; a vertical term pulls each back to its altitude.
        Returns the new positions ``[3, 3]``.
        """
        c = self.client
        dt = self.config.decision_dt
        vz = (self._z - z) / dt
        ids = [self.robot_ids[a] for a in ROBOTS]
        for _ in range(self.config.substeps):
            # Re-imposed every physics step: the velocity command is a setpoint, contacts
            # only remove its component into an obstacle for that step.
            for i, body in enumerate(ids):
                p.resetBaseVelocity(
                    body,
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
            [p.getBasePositionAndOrientation(self.robot_ids[a], physicsClientId=c)[0] for a in ROBOTS]
        )

    def in_contact(self) -> np.ndarray:
        """``[3]`` bool: whether each robot touches anything (Bullet's contact points)."""
        c = self.client
        return np.array(
            [len(p.getContactPoints(bodyA=self.robot_ids[a], physicsClientId=c)) > 0 for a in ROBOTS]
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
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1
