"""Record scripted episodes and turn them into videos, needs plots and CSV tables.

``render_episodes`` is the one-call entry point: it plays episodes with scripted policies
for all three robots and writes, per episode, a video (GIF, or MP4 when ffmpeg exists), a
PNG of the robots' ERG needs and shares over time, and a CSV of the same numbers.
Per-step series (needs, shares, rewards, tracked) cover the ``T`` env steps ``1..T``; the
reset state has no reward and is left out. ``frames`` has ``T + 1`` entries (reset + steps).
"""

from __future__ import annotations

import csv
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from needsrl.configs import InputError
from needsrl.env.tracking import TrackingEnv
from needsrl.policies import Policy, make_policy, reset_policy
from needsrl.world.config import ROBOTS, TARGET, TEAM, EnvConfig

FORMATS = ("gif", "mp4")
"""Video formats ``render_episodes`` can write."""
NEED_NAMES = ("N_E", "N_R", "N_G")
"""Existence, relatedness and growth needs, in the env's order."""
CSV_COLUMNS = ("step", "agent", *NEED_NAMES, "share_E", "share_R", "share_G", "reward", "tracked")
"""Header of the per-episode needs CSV (one row per step and agent)."""


@dataclass
class EpisodeRecord:
    """What one rendered episode produced; series are indexed by env step ``1..T``."""

    frames: list[np.ndarray]
    """``T + 1`` RGB frames: after reset, then after each step."""
    needs: dict[str, np.ndarray]
    """``[T, 3]`` raw needs (N_E, N_R, N_G) per agent."""
    shares: dict[str, np.ndarray]
    """``[T, 3]`` need shares per agent (rows sum to 1)."""
    rewards: dict[str, np.ndarray]
    """``[T]`` rewards per agent."""
    tracked: np.ndarray
    """``[T]`` bool: some team robot sees the target after the step."""
    success: bool
    """The target was tracked at every step."""
    tracked_fraction: float
    """Fraction of steps with the target tracked."""
    returns: dict[str, float]
    """Undiscounted return per agent."""

    @property
    def steps(self) -> int:
        """Number of env steps ``T``."""
        return len(self.tracked)


def run_episode(
    env: TrackingEnv,
    team_policy: str | Policy,
    target_policy: str | Policy,
    seed: int,
) -> EpisodeRecord:
    """Play one episode of ``env`` (``render_mode="rgb_array"``, all robots agents).

    Each robot gets its own policy instance from ``make_policy`` (a callable instance is
    deep-copied per robot), reset with ``np.random.default_rng(seed + k)`` for robot
    index ``k``.
    """
    if env.render_mode != "rgb_array":
        raise InputError(f"env.render_mode: got {env.render_mode!r}; allowed: 'rgb_array'")
    if tuple(env.possible_agents) != ROBOTS:
        raise InputError(
            f"env.possible_agents: got {env.possible_agents}; allowed: {list(ROBOTS)} "
            "(build the env without target_policy so that this function drives the target)"
        )
    _, infos = env.reset(seed=seed)  # first: it refuses a bad seed by name
    policies = {
        a: make_policy(team_policy if a in TEAM else target_policy, fresh=True) for a in ROBOTS
    }
    for k, a in enumerate(ROBOTS):
        reset_policy(policies[a], np.random.default_rng(seed + k))

    frames = [env.render()]
    needs: dict[str, list] = {a: [] for a in ROBOTS}
    shares: dict[str, list] = {a: [] for a in ROBOTS}
    rewards: dict[str, list] = {a: [] for a in ROBOTS}
    tracked: list[bool] = []
    while env.agents:
        state = env.world_state()  # one snapshot: every robot decides on the same state
        actions = {a: policies[a](state, a) for a in env.agents}
        _, step_rewards, _, _, infos = env.step(actions)
        frames.append(env.render())
        for a in ROBOTS:
            needs[a].append(np.asarray(infos[a]["needs"], dtype=np.float64))
            shares[a].append(np.asarray(infos[a]["shares"], dtype=np.float64))
            rewards[a].append(float(step_rewards[a]))
        tracked.append(bool(infos[TARGET]["tracked"]))

    tracked_arr = np.array(tracked, dtype=bool)
    final = infos[TARGET]
    # The final step's infos carry the episode outcome; recompute only if they do not.
    success = bool(final.get("success", bool(tracked_arr.all())))
    fraction = float(final.get("tracked_fraction", tracked_arr.mean() if len(tracked) else 0.0))
    rew = {a: np.array(rewards[a], dtype=np.float64) for a in ROBOTS}
    return EpisodeRecord(
        frames=frames,
        needs={a: np.array(needs[a]).reshape(-1, 3) for a in ROBOTS},
        shares={a: np.array(shares[a]).reshape(-1, 3) for a in ROBOTS},
        rewards=rew,
        tracked=tracked_arr,
        success=success,
        tracked_fraction=fraction,
        returns={a: float(rew[a].sum()) for a in ROBOTS},
    )


def write_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 10) -> Path:
    """Write RGB ``frames`` as a looping GIF with Pillow; returns the path.

    Pillow merges identical consecutive frames into one longer frame; frames from
    ``draw_frame`` never are identical (their progress bar grows each step).
    """
    if not frames:
        raise InputError("frames: got an empty sequence; allowed: at least one frame")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    path = Path(path)
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=max(1, round(1000 / fps)),
        loop=0,
    )
    return path


def ffmpeg_available() -> bool:
    """True when matplotlib can find an ffmpeg executable."""
    import matplotlib

    return shutil.which(matplotlib.rcParams["animation.ffmpeg_path"]) is not None


def _require_ffmpeg() -> None:
    if not ffmpeg_available():
        raise RuntimeError(
            "ffmpeg is not installed (or not on PATH), so MP4 cannot be written; "
            "install ffmpeg, or use fmt='gif' / write_gif, which needs only Pillow"
        )


def write_mp4(frames: Sequence[np.ndarray], path: str | Path, fps: float = 10) -> Path:
    """Write RGB ``frames`` as an MP4 through matplotlib's ffmpeg writer; returns the path.

    Raises ``RuntimeError`` when ffmpeg is not installed (``write_gif`` needs only Pillow).
    """
    _require_ffmpeg()
    if not frames:
        raise InputError("frames: got an empty sequence; allowed: at least one frame")
    from matplotlib.animation import FFMpegWriter
    from matplotlib.figure import Figure

    h, w = np.asarray(frames[0]).shape[:2]
    dpi = 100
    # A borderless figure exactly the frame's size, so pixels map one to one.
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    im = ax.imshow(frames[0], interpolation="nearest")
    path = Path(path)
    writer = FFMpegWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for f in frames:
            im.set_data(f)
            writer.grab_frame()
    return path


def plot_needs(record: EpisodeRecord, path: str | Path) -> Path:
    """Save a PNG: per robot, raw needs (left) and need shares (right) over the steps.

    Steps where the target is tracked are shaded green. Returns the path.
    """
    # A bare Figure renders with Agg and never touches pyplot's global backend.
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    steps = np.arange(1, record.steps + 1)
    colours = ("tab:red", "tab:blue", "tab:green")
    fig = Figure(figsize=(11, 2.6 * len(ROBOTS)), layout="constrained")
    axes = fig.subplots(len(ROBOTS), 2, sharex=True, squeeze=False)
    for row, agent in enumerate(ROBOTS):
        ax_n, ax_s = axes[row]
        for j, name in enumerate(NEED_NAMES):
            ax_n.plot(steps, record.needs[agent][:, j], color=colours[j], label=name)
        ax_s.stackplot(steps, record.shares[agent].T, colors=colours, alpha=0.75, labels=NEED_NAMES)
        ax_s.set_ylim(0, 1)
        for ax in (ax_n, ax_s):
            # Shade in axes-fraction y so the band spans the panel whatever the data range.
            ax.fill_between(
                steps,
                0,
                1,
                where=record.tracked,
                step="mid",
                color="green",
                alpha=0.12,
                transform=ax.get_xaxis_transform(),
                linewidth=0,
            )
            ax.grid(alpha=0.3)
        ax_n.set_title(f"{agent}: raw needs")
        ax_s.set_title(f"{agent}: need shares")
        ax_n.set_ylabel("need")
        ax_s.set_ylabel("share")
    axes[-1, 0].set_xlabel("step")
    axes[-1, 1].set_xlabel("step")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(Patch(color="green", alpha=0.12))
    labels.append("tracked")
    fig.suptitle(f"success={record.success}  tracked_fraction={record.tracked_fraction:.2f}")
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def write_needs_csv(record: EpisodeRecord, path: str | Path) -> Path:
    """Write ``CSV_COLUMNS`` with one row per env step ``1..T`` and agent; returns the path."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(CSV_COLUMNS)
        for t in range(record.steps):
            for a in ROBOTS:
                # ``+ 0.0`` below turns -0.0 into 0.0, so the table never shows "-0".
                n, s = record.needs[a][t], record.shares[a][t]
                out.writerow(
                    [t + 1, a, *(f"{v + 0.0:.6g}" for v in (*n, *s, record.rewards[a][t]))]
                    + [int(record.tracked[t])]
                )
    return path


def render_episodes(
    out_dir: str | Path,
    episodes: int = 1,
    seed: int = 0,
    config: EnvConfig | None = None,
    team_policy: str | Policy = "greedy_pursuit",
    target_policy: str | Policy = "evasive",
    fmt: str = "gif",
) -> list[dict[str, Any]]:
    """Play ``episodes`` scripted episodes and write their video, needs plot and CSV.

    Episode ``k`` uses env seed ``seed + k`` and writes ``episode_{k}.{fmt}``,
    ``episode_{k}_needs.png`` and ``episode_{k}_needs.csv`` into ``out_dir`` (created).
    Returns one summary dict per episode: paths, success, tracked_fraction, returns.
    """
    if fmt not in FORMATS:
        raise InputError(f"fmt: got {fmt!r}; allowed: one of {list(FORMATS)}")
    if fmt == "mp4":
        _require_ffmpeg()  # fail before playing any episode
    if not isinstance(episodes, int) or episodes < 1:
        raise InputError(f"episodes: got {episodes!r}; allowed: an integer >= 1")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"out_dir: {out} is a file; allowed: a folder (created if missing)")
    out.mkdir(parents=True, exist_ok=True)
    env = TrackingEnv(config or EnvConfig(), render_mode="rgb_array")
    writer = write_gif if fmt == "gif" else write_mp4
    summaries: list[dict[str, Any]] = []
    try:
        for k in range(episodes):
            record = run_episode(env, team_policy, target_policy, seed + k)
            fps = env.metadata.get("render_fps", 10)
            video = writer(record.frames, out / f"episode_{k}.{fmt}", fps=fps)
            plot = plot_needs(record, out / f"episode_{k}_needs.png")
            table = write_needs_csv(record, out / f"episode_{k}_needs.csv")
            summaries.append(
                {
                    "episode": k,
                    "seed": seed + k,
                    "steps": record.steps,
                    "video": str(video),
                    "needs_plot": str(plot),
                    "needs_csv": str(table),
                    "success": record.success,
                    "tracked_fraction": record.tracked_fraction,
                    "returns": record.returns,
                }
            )
    finally:
        env.close()
    return summaries
