"""Rendering: top-down Pillow frames, episode videos (GIF/MP4) and needs plots."""

from __future__ import annotations

from needsrl.render.episode import (
    EpisodeRecord,
    plot_needs,
    render_episodes,
    run_episode,
    write_gif,
    write_mp4,
)
from needsrl.render.frame import ROBOT_COLOURS, draw_frame, obstacle_colour

__all__ = [
    "ROBOT_COLOURS",
    "EpisodeRecord",
    "draw_frame",
    "obstacle_colour",
    "plot_needs",
    "render_episodes",
    "run_episode",
    "write_gif",
    "write_mp4",
]
