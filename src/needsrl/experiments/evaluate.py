"""Evaluation: success rate over 100-step episodes (the paper's Fig. 4c criterion).

Evaluation worlds are seeded from ``EVAL_SEED`` on, far from the training seeds (``seed``
to ``seed + num_envs``), so a team is never scored on the episodes it trained on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.configs import InputError, load_yaml
from needsrl.env.vector import VectorTrackingEnv
from needsrl.policies import POLICIES, make_policy, reset_policy
from needsrl.training.checkpoint import load_checkpoint, load_network
from needsrl.training.config import TrainConfig
from needsrl.world.config import TEAM, EnvConfig

EVAL_SEED = 1_000_000
"""First seed of the evaluation worlds."""


def _episodes(
    env: VectorTrackingEnv, episodes: int, act: Any, seed: int, reset: Any = None
) -> dict[str, Any]:
    """Play ``episodes`` episodes in batches of ``env.num_envs``; ``act(obs, starts)``."""
    n = env.num_envs
    success, tracked, returns = [], [], {a: [] for a in env.possible_agents}
    played = 0
    while played < episodes:
        obs, _ = env.reset(seed=seed + played)
        if reset is not None:
            reset(seed + played)
        total = {a: np.zeros(n) for a in env.possible_agents}
        starts = np.ones(n, bool)
        while True:
            obs, rewards, _, trunc, infos = env.step(act(obs, starts))
            starts[:] = False
            for a in env.possible_agents:
                total[a] += rewards[a]
            if trunc[env.possible_agents[0]].all():
                break
        take = min(n, episodes - played)
        final = infos["final_info"][env.possible_agents[0]]
        success += final["success"][:take].tolist()
        tracked += final["tracked_fraction"][:take].tolist()
        for a in env.possible_agents:
            returns[a] += total[a][:take].tolist()
        played += take
    team = [a for a in TEAM if a in returns]
    return {
        "episodes": played,
        "success_rate": float(np.mean(success)),
        "tracked_fraction": float(np.mean(tracked)),
        "team_return": float(np.mean(np.sum([returns[a] for a in team], axis=0))),
        "returns": {a: float(np.mean(r)) for a, r in returns.items()},
    }


CHECKPOINTS = {"last": "checkpoint.pt", "best": "best.pt"}
"""A run's checkpoints by name: the latest, and the networks kept at the peak of the team's
return against the sparring target (``TrainConfig.best_window``)."""


def load_run(
    run: str | Path, target: str, checkpoint: str = "last"
) -> tuple[TrainConfig, dict, str | None]:
    """A run's config, checkpoint, and the scripted target policy to play against
    (``None``: the run's trained target network). ``target``: ``self`` or a policy name;
    ``checkpoint``: a name in :data:`CHECKPOINTS`."""
    run = Path(run)
    if checkpoint not in CHECKPOINTS:
        raise InputError(f"checkpoint: got {checkpoint!r}; allowed: one of {sorted(CHECKPOINTS)}")
    cfg = load_yaml(TrainConfig, run / "config.yaml")
    if checkpoint == "best" and not (run / CHECKPOINTS["best"]).is_file():
        raise InputError(
            f"{run / CHECKPOINTS['best']}: no best checkpoint; a run keeps one only with "
            f"sparring worlds and best_window > 0 (this run: {cfg.sparring_worlds} sparring "
            f"worlds, best_window {cfg.best_window}); use --checkpoint last"
        )
    ckpt = load_checkpoint(run / CHECKPOINTS[checkpoint])
    allowed = ("self", *sorted(POLICIES))
    if target not in allowed:
        raise InputError(f"target: got {target!r}; allowed: one of {allowed}")
    if target != "self":
        return cfg, ckpt, target
    return cfg, ckpt, cfg.target if cfg.target not in ("learn", "frozen") else None


def load_agents(
    cfg: TrainConfig, ckpt: dict, spaces: dict, source: str | Path = "checkpoint"
) -> NeedsAgents:
    """Networks of the robots in ``spaces`` with the checkpoint's weights."""
    agents = NeedsAgents(spaces, cfg.agent, list(spaces))
    for a, net in agents.networks.items():
        load_network(net, ckpt["networks"][a], f"{source} ({a})")
    return agents


def evaluate_run(
    run: str | Path,
    episodes: int = 100,
    target: str = "self",
    sampled: bool = False,
    num_envs: int = 25,
    seed: int = EVAL_SEED,
    checkpoint: str = "last",
) -> dict[str, Any]:
    """Evaluate a run's team. ``target``: ``self`` (the run's own target: its trained
    network, or the scripted policy it trained against) or a scripted policy name.
    ``sampled`` draws actions from the policies; otherwise the Gaussian means are used.
    ``checkpoint``: ``last`` or ``best`` (:data:`CHECKPOINTS`)."""
    cfg, ckpt, scripted = load_run(run, target, checkpoint)
    env = VectorTrackingEnv(cfg.env, min(num_envs, episodes), target_policy=scripted)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = load_agents(cfg, ckpt, spaces, source=run)
    torch.manual_seed(seed)
    holder: dict[str, Any] = {}

    def act(obs: dict, starts: np.ndarray) -> dict[str, np.ndarray]:
        if starts.all():
            holder["states"] = agents.initial_states(env.num_envs)
        t_obs = {a: to_torch(obs[a]) for a in env.possible_agents}
        with torch.inference_mode():
            dec = agents.act(
                t_obs, holder["states"], torch.as_tensor(starts, dtype=torch.float32), not sampled
            )
        holder["states"] = {a: d.state for a, d in dec.items()}
        return {a: d.action.numpy() for a, d in dec.items()}

    try:
        result = _episodes(env, episodes, act, seed)
    finally:
        env.close()
    opponent = target if target != "self" else (scripted or "self (trained target)")
    return {
        "run": str(run),
        "checkpoint": checkpoint,
        "update": ckpt["counters"]["update"],
        "target": opponent,
        "actions": "sampled" if sampled else "mean",
        **result,
    }


def evaluate_scripted(
    team: str,
    target: str = "evasive",
    episodes: int = 100,
    config: EnvConfig | None = None,
    num_envs: int = 25,
    seed: int = EVAL_SEED,
) -> dict[str, Any]:
    """Baselines on the evaluation worlds: a scripted team (a policy name, ``random``
    for uniform random actions, or ``static`` for zero actions) against a scripted target."""
    config = config or EnvConfig()
    env = VectorTrackingEnv(config, min(num_envs, episodes), target_policy=target)
    n = env.num_envs
    rng = np.random.default_rng(seed)
    policies: dict[tuple[int, str], Any] = {}
    if team not in ("random", "static"):
        policies = {(b, a): make_policy(team) for b in range(n) for a in TEAM}

    def reset(s: int) -> None:
        for (b, _), p in policies.items():
            reset_policy(p, np.random.default_rng(s + b))

    def act(obs: dict, starts: np.ndarray) -> dict[str, np.ndarray]:
        if team == "random":
            return {a: rng.uniform(-1, 1, (n, 2)) for a in TEAM}
        if team == "static":
            return {a: np.zeros((n, 2)) for a in TEAM}
        states = [env.world_state(b) for b in range(n)]
        return {a: np.stack([policies[b, a](states[b], a) for b in range(n)]) for a in TEAM}

    try:
        result = _episodes(env, episodes, act, seed, reset)
    finally:
        env.close()
    return {"team": team, "target": target, **result}


__all__ = ["EVAL_SEED", "evaluate_run", "evaluate_scripted"]
