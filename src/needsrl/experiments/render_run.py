"""Play one episode of a trained run and write its GIF, needs plot and needs CSV."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from needsrl.agents.runtime import to_torch
from needsrl.env.tracking import TrackingEnv
from needsrl.experiments.evaluate import EVAL_SEED, load_agents, load_run
from needsrl.policies import make_policy, reset_policy
from needsrl.render.episode import EpisodeRecord, plot_needs, write_gif, write_needs_csv
from needsrl.world.config import ROBOTS, TARGET, TEAM


def render_run(
    run: str | Path, out_dir: str | Path, target: str = "self", seed: int = EVAL_SEED
) -> dict[str, Any]:
    """One evaluation episode of ``run``'s team (mean actions) against ``target``:
    ``self`` (the run's own target) or a scripted policy name."""
    out = Path(out_dir)
    cfg, ckpt, scripted = load_run(run, target)
    env = TrackingEnv(cfg.env, render_mode="rgb_array")  # every robot an agent; we drive all
    learned = list(TEAM) if scripted else list(ROBOTS)
    agents = load_agents(cfg, ckpt, {a: env.observation_space(a) for a in learned}, source=run)
    target_policy = make_policy(scripted) if scripted else None
    if target_policy is not None:
        reset_policy(target_policy, np.random.default_rng(seed))
    obs, infos = env.reset(seed=seed)
    states, starts = agents.initial_states(1), torch.ones(1)
    frames = [env.render()]
    log: dict[str, dict[str, list]] = {
        k: {a: [] for a in ROBOTS} for k in ("needs", "shares", "rewards")
    }
    tracked = []
    while env.agents:
        batch = {a: to_torch({k: v[None] for k, v in obs[a].items()}) for a in learned}
        with torch.inference_mode():
            dec = agents.act(batch, states, starts, deterministic=True)
        actions = {a: d.action.numpy()[0] for a, d in dec.items()}
        if target_policy is not None:
            actions[TARGET] = target_policy(env.world_state(), TARGET)
        states, starts = {a: d.state for a, d in dec.items()}, torch.zeros(1)
        obs, rewards, _, _, infos = env.step(actions)
        frames.append(env.render())
        for a in ROBOTS:
            log["needs"][a].append(infos[a]["needs"])
            log["shares"][a].append(infos[a]["shares"])
            log["rewards"][a].append(rewards[a])
        tracked.append(bool(infos[TARGET]["tracked"]))
    env.close()
    rewards = {a: np.array(r) for a, r in log["rewards"].items()}
    record = EpisodeRecord(
        frames=frames,
        needs={a: np.array(v) for a, v in log["needs"].items()},
        shares={a: np.array(v) for a, v in log["shares"].items()},
        rewards=rewards,
        tracked=np.array(tracked),
        success=bool(infos[TARGET]["success"]),
        tracked_fraction=float(infos[TARGET]["tracked_fraction"]),
        returns={a: float(r.sum()) for a, r in rewards.items()},
    )
    out.mkdir(parents=True, exist_ok=True)
    return {
        "video": str(write_gif(record.frames, out / "episode.gif")),
        "needs_plot": str(plot_needs(record, out / "episode_needs.png")),
        "needs_csv": str(write_needs_csv(record, out / "episode_needs.csv")),
        "target": scripted or "self (trained target)",
        "success": record.success,
        "tracked_fraction": record.tracked_fraction,
        "returns": record.returns,
    }
