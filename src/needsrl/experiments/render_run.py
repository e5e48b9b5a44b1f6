"""Play one evaluation episode of a trained run and write its GIF, needs plot and needs CSV.

The episode is evaluation episode ``episode`` (0 by default) of ``needsrl evaluate``: the
same loop, seeds and target policy, in a one-world env.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from needsrl.configs import InputError
from needsrl.env.core import acting_robots
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import NetworkActor, play_episodes
from needsrl.experiments.evaluate import EVAL_SEED, load_agents, load_run, opponent
from needsrl.render.episode import EpisodeRecord, plot_needs, write_gif, write_needs_csv
from needsrl.world.config import ROBOTS, TARGET

OUTPUTS = ("episode.gif", "episode_needs.png", "episode_needs.csv")
"""The files render_run writes into its output folder."""


def render_run(
    run: str | Path,
    out_dir: str | Path,
    target: str = "self",
    checkpoint: str = "last",
    episode: int = 0,
    seed: int = EVAL_SEED,
) -> dict[str, Any]:
    """Evaluation episode ``episode`` of ``run``'s team (mean actions) against ``target``:
    ``self`` (the run's own target) or a scripted policy name."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} is a file; allowed: a folder (created if missing)")
    if not isinstance(episode, int) or episode < 0:
        raise InputError(f"episode: got {episode!r}; allowed: an integer >= 0")
    cfg, ckpt = load_run(run, checkpoint)
    scripted = opponent(cfg, target)
    agents = load_agents(cfg, ckpt, acting_robots(cfg.env, scripted), run)
    env = VectorTrackingEnv(cfg.env, 1, target_policy=scripted, autoreset=False)
    log: dict[str, dict[str, list]] = {
        k: {a: [] for a in ROBOTS} for k in ("needs", "shares", "rewards")
    }
    tracked: list[bool] = []
    frames: list[np.ndarray] = []

    def record(env: VectorTrackingEnv, rewards: dict, infos: dict) -> None:
        frames.append(env.render_frame(0))
        for a, values in env.robot_needs(0).items():
            log["needs"][a].append(values["needs"])
            log["shares"][a].append(values["shares"])
            log["rewards"][a].append(float(values["reward"]))
        tracked.append(bool(infos[env.possible_agents[0]]["tracked"][0]))

    class Recording(NetworkActor):
        def reset(self, env: VectorTrackingEnv, seed: int) -> None:
            super().reset(env, seed)
            frames.append(env.render_frame(0))  # the start, before the first step

    try:
        result = play_episodes(env, 1, Recording(agents), seed + episode, on_step=record)
    finally:
        env.close()
    rewards = {a: np.array(r) for a, r in log["rewards"].items()}
    record_ = EpisodeRecord(
        frames=frames,
        needs={a: np.array(v) for a, v in log["needs"].items()},
        shares={a: np.array(v) for a, v in log["shares"].items()},
        rewards=rewards,
        tracked=np.array(tracked),
        success=bool(result.success[0]),
        tracked_fraction=float(result.tracked_fraction[0]),
        returns={a: float(r.sum()) for a, r in rewards.items()},
    )
    out.mkdir(parents=True, exist_ok=True)
    return {
        "video": str(write_gif(record_.frames, out / OUTPUTS[0])),
        "needs_plot": str(plot_needs(record_, out / OUTPUTS[1])),
        "needs_csv": str(write_needs_csv(record_, out / OUTPUTS[2])),
        "checkpoint": checkpoint,
        "episode": episode,
        "target": scripted or "self (trained target)",
        "success": record_.success,
        "tracked_fraction": record_.tracked_fraction,
        "team_return": float(sum(np.sum(rewards[a]) for a in ROBOTS if a != TARGET)),
        "returns": record_.returns,
    }
