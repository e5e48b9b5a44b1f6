"""Tests of the Pillow renderer and the episode recorder (needsrl.render)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from PIL import Image

from needsrl import ROBOTS, TARGET, UAV, UGV, EnvConfig, make_env
from needsrl.render import (
    ROBOT_COLOURS,
    draw_frame,
    obstacle_colour,
    render_episodes,
    run_episode,
    write_mp4,
)
from needsrl.render import episode as episode_mod
from needsrl.render.frame import BACKGROUND
from needsrl.world.layout import fixed_layout
from needsrl.world.state import WorldState

TALL = (10.0, 10.0, 4.0, 6.0)
LOW = (-10.0, -10.0, 4.0, 1.0)
POSITIONS = {UAV: (0.0, 0.0), UGV: (5.0, -5.0), TARGET: (-5.0, 5.0)}


def make_state(config: EnvConfig | None = None, step: int = 0) -> WorldState:
    """A hand-placed state: one tall and one low obstacle, robots apart from them."""
    config = config or EnvConfig(layout=(TALL, LOW))
    return WorldState(
        config=config,
        layout=fixed_layout(config),
        positions={a: np.array(p) for a, p in POSITIONS.items()},
        headings={UAV: 0.0, UGV: np.pi / 2, TARGET: -np.pi / 4},
        velocities={a: np.zeros(2) for a in ROBOTS},
        destination=np.array([15.0, -15.0]),
        step=step,
        sees_target={UAV: True, UGV: False},
        comm_link=True,
    )


def pixel(state: WorldState, x: float, y: float) -> tuple[int, int]:
    """(row, col) of world point (x, y)."""
    cfg = state.config
    ppm, half = cfg.render_pixels_per_metre, cfg.arena_size / 2
    return int((half - y) * ppm), int((x + half) * ppm)


def trail_of(state: WorldState, steps: int = 5) -> np.ndarray:
    """A straight [T, 3, 2] trail ending at the robots' positions."""
    end = np.array([state.positions[a] for a in ROBOTS])
    offsets = np.linspace(-3.0, 0.0, steps)[:, None, None] * np.array([1.0, 0.0])
    return end[None] + offsets


def test_frame_dtype_and_shape() -> None:
    state = make_state()
    img = draw_frame(state, trail_of(state), True)
    n = round(state.config.arena_size * state.config.render_pixels_per_metre)
    assert img.dtype == np.uint8
    assert img.shape == (n, n, 3)
    cfg = EnvConfig(layout=(TALL, LOW), arena_size=30.0, render_pixels_per_metre=7.3)
    assert draw_frame(make_state(cfg), np.zeros((1, 3, 2)), False).shape == (219, 219, 3)


def test_obstacles_drawn_and_tall_differs_from_low() -> None:
    state = make_state()
    img = draw_frame(state, trail_of(state), False)
    tall = img[pixel(state, *TALL[:2])]
    low = img[pixel(state, *LOW[:2])]
    assert tuple(tall) != BACKGROUND and tuple(low) != BACKGROUND
    assert tuple(tall) != tuple(low)
    assert tuple(tall) == obstacle_colour(TALL[3], state.config)
    assert tuple(low) == obstacle_colour(LOW[3], state.config)
    # Darker when taller, within each layer and across layers.
    cfg = state.config
    shades = [sum(obstacle_colour(h, cfg)) for h in (0.5, 2.0, 4.0, 8.0)]
    assert shades == sorted(shades, reverse=True) and len(set(shades)) == 4


def test_robot_colours_near_robots() -> None:
    state = make_state()
    img = draw_frame(state, trail_of(state), True)
    for agent, (x, y) in POSITIONS.items():
        r, c = pixel(state, x, y)
        patch = img[r - 2 : r + 3, c - 2 : c + 3].reshape(-1, 3)
        assert (patch == ROBOT_COLOURS[agent]).all(-1).any(), agent


def test_link_trail_and_progress_change_the_frame() -> None:
    state = make_state()
    trail = trail_of(state)
    base = draw_frame(state, trail, False)
    assert not np.array_equal(base, draw_frame(state, trail, True))
    assert not np.array_equal(base, draw_frame(state, trail[:1], False))
    assert not np.array_equal(base, draw_frame(make_state(step=1), trail, False))


def test_frame_of_a_played_episode_has_the_arena_size() -> None:
    # Its speed is measured by `needsrl bench env` (frames/s), not asserted here.
    env = make_env(EnvConfig(), render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(50):
        env.step({a: np.full(2, 0.5, np.float32) for a in env.agents})
    frame = env.render()
    env.close()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8


def test_run_episode_record() -> None:
    env = make_env(EnvConfig(max_steps=5), render_mode="rgb_array")
    record = run_episode(env, "greedy_pursuit", "evasive", seed=1)
    env.close()
    assert len(record.frames) == 6 and record.steps == 5
    for a in ROBOTS:
        assert record.needs[a].shape == (5, 3) and record.shares[a].shape == (5, 3)
        np.testing.assert_allclose(record.shares[a].sum(1), 1.0, atol=1e-5)
        assert record.rewards[a].shape == (5,)
        assert record.returns[a] == pytest.approx(record.rewards[a].sum())
    assert record.tracked.dtype == bool
    assert record.tracked_fraction == pytest.approx(record.tracked.mean())
    assert record.success == bool(record.tracked.all())


def test_run_episode_needs_all_robots_as_agents() -> None:
    env = make_env(EnvConfig(max_steps=5), render_mode="rgb_array", target_policy="evasive")
    with pytest.raises(ValueError, match="possible_agents"):
        run_episode(env, "greedy_pursuit", "evasive", seed=0)
    env.close()


def test_render_episodes_writes_files(tmp_path) -> None:
    out = tmp_path / "renders"
    summaries = render_episodes(out, episodes=1, config=EnvConfig(max_steps=10))
    assert len(summaries) == 1
    s = summaries[0]
    assert set(s) >= {"video", "needs_plot", "needs_csv", "success", "tracked_fraction", "returns"}
    assert set(s["returns"]) == set(ROBOTS)
    with Image.open(out / "episode_0.gif") as gif:
        assert gif.n_frames == 11  # the reset frame plus one per step
    with Image.open(out / "episode_0_needs.png") as png:
        assert png.format == "PNG"
    with open(out / "episode_0_needs.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(episode_mod.CSV_COLUMNS)
    assert len(rows) - 1 == 3 * 10  # steps 1..10 per agent; the reset step has no reward
    assert {r[1] for r in rows[1:]} == set(ROBOTS)
    assert s["video"] == str(out / "episode_0.gif")


def test_bad_fmt_raises(tmp_path) -> None:
    with pytest.raises(ValueError, match=r"fmt.*'gif'.*'mp4'"):
        render_episodes(tmp_path / "x", fmt="avi")
    assert not (tmp_path / "x").exists()


def test_mp4_without_ffmpeg_raises(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(episode_mod, "ffmpeg_available", lambda: False)
    with pytest.raises(RuntimeError, match="ffmpeg is not installed"):
        write_mp4([np.zeros((4, 4, 3), np.uint8)], tmp_path / "a.mp4")
    with pytest.raises(RuntimeError, match="GIF|gif"):
        render_episodes(tmp_path / "y", fmt="mp4")


def test_occluded_frames_shade_what_the_uav_cannot_see():
    import needsrl
    from needsrl.render.frame import HIDDEN

    shaded = {}
    for scenario in ("paper", "occluded"):
        env = needsrl.make_env(scenario=scenario, render_mode="rgb_array")
        env.reset(seed=4)
        img = env.render()
        env.close()
        shaded[scenario] = int((img == np.array(HIDDEN, np.uint8)).all(-1).sum())
    assert shaded["paper"] == 0
    assert shaded["occluded"] > 100  # tall blocks in a 10 m view cast shadows
