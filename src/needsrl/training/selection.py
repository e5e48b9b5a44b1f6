"""Checkpoint selection: best.pt holds the networks whose held-out validation score peaked.

Validation plays ``select_episodes`` episodes (mean actions) against the scripted
``select_target`` on seeds from :data:`SELECT_SEED`: neither the opponent nor the seeds of
the reported evaluation (``EVAL_SEED``), so a score reported from best.pt was not also the
score that picked it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from needsrl.agents.runtime import NeedsAgents
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import NetworkActor, play_episodes
from needsrl.training.checkpoint import save_checkpoint
from needsrl.training.config import TrainConfig

SELECT_SEED = 2_000_000
"""First seed of the validation worlds that pick best.pt: neither the training seeds
(``seed`` on) nor the evaluation seeds (``EVAL_SEED`` = 1,000,000 on)."""


class BestSelector:
    """Scores the team on the validation worlds and writes ``best.pt`` when it peaks."""

    def __init__(self, cfg: TrainConfig, path: Path) -> None:
        self.cfg, self.path = cfg, path
        self.best_score = float("-inf")
        """The highest validation team return so far (saved in checkpoint.pt for resume)."""
        self.env: VectorTrackingEnv | None = None  # built on first use

    def __call__(self, agents: NeedsAgents, payload: Callable[[], dict[str, Any]]) -> dict:
        """Score ``agents``; on a new peak, save ``payload()`` (the networks scored) to
        best.pt with the score in its counters. Returns the validation metrics."""
        cfg = self.cfg
        if self.env is None:
            self.env = VectorTrackingEnv(
                cfg.env,
                min(cfg.select_episodes, 10),
                target_policy=cfg.select_target,
                autoreset=False,
            )
        log = play_episodes(self.env, cfg.select_episodes, NetworkActor(agents), SELECT_SEED)
        result = log.summary()
        score = result["team_return"]
        if score > self.best_score:
            self.best_score = score
            data = payload()
            data["counters"]["best_score"] = score
            save_checkpoint(self.path, data)
        return {
            "charts/select_team_return": score,
            "charts/select_success_rate": result["success_rate"],
        }

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None
