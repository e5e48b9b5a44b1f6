"""Play one evaluation episode of a trained run and write its GIF, needs plot and needs CSV,
and what its needs predictors made of the episode (``render.predictions``).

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
from needsrl.render.predictions import PredictionRecord, plot_predictions, write_predictions_csv
from needsrl.world.config import ROBOTS, TARGET, TEAM

OUTPUTS = (
    "episode.gif",
    "episode_needs.png",
    "episode_needs.csv",
    "episode_predictions.png",
    "episode_predictions.csv",
)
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

    preds: dict[str, dict[str, list]] = {k: {} for k in ("truth", "predicted", "aligned")}

    class Recording(NetworkActor):
        def reset(self, env: VectorTrackingEnv, seed: int) -> None:
            super().reset(env, seed)
            self.env = env
            frames.append(env.render_frame(0))  # the start, before the first step

        def __call__(self, obs: dict) -> dict:
            # The other side's shares at the state this decision sees: the training label.
            shares = {a: v["shares"] for a, v in self.env.robot_needs(0).items()}
            team = np.mean([shares[a] for a in TEAM], axis=0)
            actions = super().__call__(obs)
            for a, d in self.last.items():
                truth = team if a == TARGET else shares[TARGET]
                preds["truth"].setdefault(a, []).append(truth)
                preds["predicted"].setdefault(a, []).append(d.prediction[0].numpy().copy())
                preds["aligned"].setdefault(a, []).append(d.aligned[0].numpy().copy())
            return actions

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
    predictions = PredictionRecord(
        **{k: {a: np.array(v) for a, v in series.items()} for k, series in preds.items()}
    )
    out.mkdir(parents=True, exist_ok=True)
    return {
        "video": str(write_gif(record_.frames, out / OUTPUTS[0])),
        "needs_plot": str(plot_needs(record_, out / OUTPUTS[1])),
        "needs_csv": str(write_needs_csv(record_, out / OUTPUTS[2])),
        "predictions_plot": str(plot_predictions(predictions, out / OUTPUTS[3])),
        "predictions_csv": str(write_predictions_csv(predictions, out / OUTPUTS[4])),
        "prediction_errors": predictions.errors(),
        "checkpoint": checkpoint,
        "episode": episode,
        "target": scripted or "self (trained target)",
        "success": record_.success,
        "tracked_fraction": record_.tracked_fraction,
        "team_return": float(sum(np.sum(rewards[a]) for a in ROBOTS if a != TARGET)),
        "returns": record_.returns,
    }
