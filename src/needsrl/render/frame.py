"""Top-down RGB frames of the tracking world, drawn with Pillow (no OpenGL, no display).

The picture is the arena seen from above with the world's y axis pointing up: obstacles
shaded by height, the target's destination, the robots' trails, the robots as discs with
their view ranges (in the occluded scenario, shaded: the ground within the UAV's range that
its camera cannot see), and the UAV-UGV communication link. A thin bar along the top edge shows
the episode's progress (``state.step / max_steps``), which also keeps consecutive frames
distinct so that GIF writers do not merge them.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from needsrl.world.config import ROBOTS, TARGET, UAV, UGV, EnvConfig
from needsrl.world.state import WorldState

RGB = tuple[int, int, int]

BACKGROUND: RGB = (246, 244, 238)
"""Free floor."""
WALL: RGB = (70, 70, 70)
"""The arena's border."""
PROGRESS: RGB = (150, 150, 150)
"""The episode-progress bar along the top edge."""
ROBOT_COLOURS: dict[str, RGB] = {UAV: (30, 90, 220), UGV: (20, 150, 50), TARGET: (215, 35, 35)}
"""Disc colour of each robot."""
TRAIL_COLOURS: dict[str, RGB] = {
    UAV: (120, 160, 240),
    UGV: (110, 200, 120),
    TARGET: (240, 130, 130),
}
"""Trail colour of each robot (a lighter shade of its disc)."""
VIEW_COLOURS: dict[str, RGB] = {UAV: (150, 180, 240), UGV: (90, 180, 100), TARGET: (230, 120, 120)}
"""Outline colour of each robot's view range."""
DESTINATION: RGB = (170, 20, 120)
"""The target's destination marker."""
LINK: RGB = (60, 60, 160)
"""The UAV-UGV communication link."""
TICK: RGB = (20, 20, 20)
"""A ground robot's heading tick."""
HIDDEN: RGB = (205, 205, 215)
"""In the occluded scenario: the in-range ground that the UAV's camera cannot see."""

# Low obstacles (the UAV flies over them) are sand-coloured, tall ones slate blue-grey;
# within each family the colour runs from the light to the dark end as height grows.
_LOW_LIGHT, _LOW_DARK = np.array([232, 214, 170]), np.array([176, 140, 80])
_TALL_LIGHT, _TALL_DARK = np.array([120, 128, 150]), np.array([40, 44, 62])


def obstacle_colour(height: float, config: EnvConfig) -> RGB:
    """Fill colour of an obstacle of ``height``: a hue per layer, darker when taller."""
    if height <= config.flight_altitude:
        lo, hi, light, dark = 0.0, config.flight_altitude, _LOW_LIGHT, _LOW_DARK
    else:
        lo, hi, light, dark = config.flight_altitude, config.wall_height, _TALL_LIGHT, _TALL_DARK
    t = float(np.clip((height - lo) / max(hi - lo, 1e-9), 0.0, 1.0))
    c = light + t * (dark - light)
    return (int(c[0]), int(c[1]), int(c[2]))


def frame_size(config: EnvConfig) -> int:
    """Side of a frame in pixels: the arena at ``render_pixels_per_metre``."""
    return max(1, round(config.arena_size * config.render_pixels_per_metre))


class _Pixels:
    """World metres -> image pixels (origin at the arena's centre, y up, rows down)."""

    def __init__(self, config: EnvConfig) -> None:
        self.ppm = config.render_pixels_per_metre
        self.half = config.arena_size / 2

    def __call__(self, x: float, y: float) -> tuple[float, float]:
        return ((x + self.half) * self.ppm, (self.half - y) * self.ppm)

    def box(self, x: float, y: float, r: float) -> tuple[float, float, float, float]:
        """Pixel bounding box of the circle of radius ``r`` metres around ``(x, y)``."""
        u, v = self(x, y)
        rp = r * self.ppm
        return (u - rp, v - rp, u + rp, v + rp)


def _dashed(
    draw: ImageDraw.ImageDraw,
    a: tuple[float, float],
    b: tuple[float, float],
    colour: RGB,
    dash: float = 6.0,
) -> None:
    """A dashed line from ``a`` to ``b`` in pixels (Pillow has no dash style)."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    if length < 1e-9:
        return
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    s = 0.0
    while s < length:
        e = min(s + dash, length)
        draw.line([(a[0] + ux * s, a[1] + uy * s), (a[0] + ux * e, a[1] + uy * e)], colour, 1)
        s += 2 * dash


def _draw_static(draw: ImageDraw.ImageDraw, state: WorldState, px: _Pixels, size: int) -> None:
    """Walls, obstacles and the destination."""
    cfg = state.config
    border = max(2, round(0.25 * px.ppm))
    draw.rectangle((0, 0, size - 1, size - 1), outline=WALL, width=border)
    for x, y, side, height in state.layout.obstacles:
        u0, v0 = px(x - side / 2, y + side / 2)  # top-left corner in pixels (y flipped)
        u1, v1 = px(x + side / 2, y - side / 2)
        draw.rectangle(
            (u0, v0, max(u0, u1 - 1), max(v0, v1 - 1)), fill=obstacle_colour(height, cfg)
        )
    # The destination as an X; at least a few pixels so it stays visible at low scales.
    u, v = px(*state.destination)
    r = max(4.0, 0.5 * px.ppm)
    draw.line([(u - r, v - r), (u + r, v + r)], DESTINATION, 2)
    draw.line([(u - r, v + r), (u + r, v - r)], DESTINATION, 2)
    # Progress bar over the top wall: how far the episode is through max_steps.
    frac = min(max(state.step / cfg.max_steps, 0.0), 1.0)
    if frac > 0:
        draw.rectangle((0, 0, round(frac * (size - 1)), max(1, border // 2)), fill=PROGRESS)


def _draw_hidden(draw: ImageDraw.ImageDraw, state: WorldState, px: _Pixels) -> None:
    """Shade the free cells within the UAV's range that its camera cannot see (occluded):
    the same map the UAV observes, from the same sensor."""
    from needsrl.env.spaces import make_sensors  # local: the env imports rendering
    from needsrl.sensing.maps import FREE, UNKNOWN, terrain_boxes, terrain_heights

    cfg = state.config
    sensor = make_sensors(cfg)[UAV]
    lo, hi, codes = terrain_boxes(state.layout, cfg.uav.obs_range + 2.0)
    pos = state.positions[UAV]
    heights = terrain_heights(state.layout, cfg.wall_height)
    seen = sensor.terrain(lo, hi, codes, pos, 0.0, heights)
    open_view = sensor.terrain(lo, hi, codes, pos, 0.0, np.zeros_like(heights))
    hidden = (seen == UNKNOWN) & (open_view == FREE)  # in range, free, and out of sight
    centres = sensor.cell_centres(pos, 0.0)
    r = sensor.cell / 2
    for x, y in centres[hidden]:
        u0, v0 = px(x - r, y + r)
        u1, v1 = px(x + r, y - r)
        draw.rectangle((u0, v0, max(u0, u1 - 1), max(v0, v1 - 1)), fill=HIDDEN)


def _draw_views(draw: ImageDraw.ImageDraw, state: WorldState, px: _Pixels) -> None:
    """The UAV's circular view and the ground robots' camera wedges (outlines)."""
    cfg = state.config
    for agent in ROBOTS:
        robot = cfg.robot(agent)
        x, y = state.positions[agent]
        bbox = px.box(x, y, robot.obs_range)
        if agent == UAV or robot.fov_deg >= 360:
            draw.ellipse(bbox, outline=VIEW_COLOURS[agent], width=1)
            continue
        # Pillow's angles run clockwise from +x in image space, i.e. minus world angles.
        centre = -math.degrees(state.headings[agent])
        half = robot.fov_deg / 2
        draw.pieslice(bbox, centre - half, centre + half, outline=VIEW_COLOURS[agent], width=1)


def _draw_robots(draw: ImageDraw.ImageDraw, state: WorldState, px: _Pixels) -> None:
    """Robot discs (ground robots first: the UAV flies above them) and heading ticks."""
    for agent in (UGV, TARGET, UAV):
        x, y = state.positions[agent]
        rp = max(3.0, state.config.robot(agent).radius * px.ppm)  # stay visible when zoomed out
        u, v = px(x, y)
        draw.ellipse((u - rp, v - rp, u + rp, v + rp), fill=ROBOT_COLOURS[agent])
        if agent != UAV:
            h = state.headings[agent]
            # From the rim outwards, so the disc's own colour stays visible at its centre.
            a = (u + rp * 0.5 * math.cos(h), v - rp * 0.5 * math.sin(h))
            b = (u + (rp + 4) * math.cos(h), v - (rp + 4) * math.sin(h))
            draw.line([a, b], TICK, 2)


def draw_frame(state: WorldState, trail: np.ndarray, comm_link: bool) -> np.ndarray:
    """A top-down ``uint8 [H, W, 3]`` picture of ``state``.

    ``trail`` is ``[T, 3, 2]``: the robots' positions per step so far in ``ROBOTS`` order
    (uav, ugv, target); ``comm_link`` draws a dashed UAV-UGV line when the team can talk.
    ``H = W = round(arena_size * render_pixels_per_metre)``.
    """
    size = frame_size(state.config)
    px = _Pixels(state.config)
    img = Image.new("RGB", (size, size), BACKGROUND)
    draw = ImageDraw.Draw(img)
    _draw_static(draw, state, px, size)
    if state.config.occluded:
        _draw_hidden(draw, state, px)
    trail = np.asarray(trail, dtype=np.float64).reshape(-1, len(ROBOTS), 2)
    if len(trail) >= 2:
        # Pixel coordinates of all trails in one vectorised transform.
        uv = np.stack([(trail[..., 0] + px.half) * px.ppm, (px.half - trail[..., 1]) * px.ppm], -1)
        for i, agent in enumerate(ROBOTS):
            draw.line([tuple(p) for p in uv[:, i].tolist()], TRAIL_COLOURS[agent], 2)
            # The start, as a hollow square in the trail's colour (the disc marks the end).
            u, v = uv[0, i]
            draw.rectangle([u - 4, v - 4, u + 4, v + 4], outline=TRAIL_COLOURS[agent], width=2)
    _draw_views(draw, state, px)
    if comm_link:
        _dashed(draw, px(*state.positions[UAV]), px(*state.positions[UGV]), LINK)
    _draw_robots(draw, state, px)
    return np.asarray(img, dtype=np.uint8)
