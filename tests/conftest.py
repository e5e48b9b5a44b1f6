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


QUICK_FIG4 = ["--quick", "--seeds", "2", "--episodes", "2", "--workers", "1", "--quiet"]
"""``reproduce fig4``'s options for the tiny pipeline the tests share."""


@pytest.fixture(scope="session")
def quick_fig4(tmp_path_factory):
    """A quick ``reproduce fig4`` (2 seeds a variant), trained and drawn once per session:
    tests read it or copy it, and must not change what is in it."""
    from needsrl.cli.main import main

    out = tmp_path_factory.mktemp("quick_fig4") / "fig4"
    assert main(["reproduce", "fig4", "--out", str(out), *QUICK_FIG4]) == 0
    return out
