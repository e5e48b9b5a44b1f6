"""Shared fixtures and helpers for the needsrl tests."""

from __future__ import annotations

import numpy as np
import pytest

from needsrl import EnvConfig, make_env


def place(env, positions, headings=None) -> None:
    """Put the robots of a single env at ``positions [3, 2]`` (uav, ugv, target).

    Rebuilds the Bullet client of world 0 and keeps the core's state consistent with it.
    """
    core = env.core
    positions = np.asarray(positions, dtype=np.float64)
    core.pos[0] = positions
    core.z[0] = [core.config.flight_altitude, core.config.ugv.radius, core.config.target.radius]
    if headings is not None:
        core.heading[0] = headings
    core.physics[0].build(core.layouts[0], positions, core.pad, rebuild=True)


@pytest.fixture
def env():
    e = make_env(EnvConfig())
    yield e
    e.close()
