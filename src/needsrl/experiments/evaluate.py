"""Evaluation: success rate over 100-step episodes (the paper's Fig. 4c criterion).

Evaluation worlds are seeded from ``EVAL_SEED`` on, far from the training seeds (``seed``
to ``seed + num_envs``) and from the validation seeds that pick best.pt (2,000,000 on), so a
team is never scored on the episodes it trained on or was selected on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from needsrl.agents.networks import FixedNeeds
from needsrl.agents.runtime import NeedsAgents
from needsrl.configs import InputError, apply_overrides, load_yaml, to_dict
from needsrl.env.core import acting_robots
from needsrl.env.spaces import observation_spaces
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import (
    Actor,
    JointActor,
    NetworkActor,
    ScriptedTeam,
    play_episodes,
)
from needsrl.policies import TARGET_POLICIES, TEAM_POLICIES, Policy
from needsrl.training.checkpoint import check_belongs, load_checkpoint, load_network
from needsrl.training.config import RESUMABLE, TrainConfig
from needsrl.training.selection import SELECT_SEED
from needsrl.world.config import TARGET, TEAM, EnvConfig

EVAL_SEED = 1_000_000
"""First seed of the evaluation worlds."""

SCRIPTED_TEAMS = (*TEAM_POLICIES, "random", "static")
"""Scripted teams of the evaluations: the team policies, uniform random actions, zeros."""

CHECKPOINTS = {"last": "checkpoint.pt", "best": "best.pt"}
"""A run's checkpoints by name: the latest, and the networks that scored best on the
held-out validation worlds (``TrainConfig.select_every``)."""


def load_run(run: str | Path, checkpoint: str = "last") -> tuple[TrainConfig, dict]:
    """A run's config and checkpoint, refused unless they belong together (the same config
    as ``config.yaml``, this version). ``checkpoint``: a name in :data:`CHECKPOINTS`."""
    run = Path(run)
    if checkpoint not in CHECKPOINTS:
        raise InputError(f"checkpoint: got {checkpoint!r}; allowed: one of {sorted(CHECKPOINTS)}")
    if not (run / "config.yaml").is_file():
        raise InputError(f"{run}: no config.yaml there (expected a run folder)")
    cfg = load_yaml(TrainConfig, run / "config.yaml")
    path = run / CHECKPOINTS[checkpoint]
    if checkpoint == "best" and not path.is_file():
        raise InputError(
            f"{path}: no best checkpoint; a run keeps one only with select_every > 0 (this "
            f"run: {cfg.select_every}) after its first selection; use --checkpoint last"
        )
    ckpt = load_checkpoint(path)
    # A resume may have raised the budget in config.yaml since this checkpoint was written.
    check_belongs(ckpt, to_dict(cfg), path, run / "config.yaml", ignore=RESUMABLE)
    return cfg, ckpt


def opponent(cfg: TrainConfig, target: str) -> str | None:
    """The scripted target policy to play (``None``: the run's trained target network).
    ``target``: ``self`` (the run's own target) or a policy name."""
    allowed = ("self", *TARGET_POLICIES)
    if target not in allowed:
        raise InputError(f"target: got {target!r}; allowed: one of {allowed}")
    if target != "self":
        return target
    return cfg.target if cfg.target not in ("learn", "frozen") else None


def parse_shares(field: str, value: str | Sequence[float] | None) -> torch.Tensor | None:
    """``"E,R,G"`` (or three numbers) -> a share vector ``[3]``; refused unless three
    numbers >= 0 summing to 1."""
    if value is None:
        return None
    try:
        parts = [float(x) for x in (value.split(",") if isinstance(value, str) else value)]
    except (TypeError, ValueError):
        parts = []
    ok = len(parts) == 3 and all(x >= 0 for x in parts) and abs(sum(parts) - 1) < 1e-6
    if not ok:
        raise InputError(f"{field}: got {value!r}; allowed: three shares E,R,G >= 0 summing to 1")
    return torch.tensor(parts, dtype=torch.float32)


def _shares_list(shares: torch.Tensor | None) -> list[float] | None:
    """A fixed share vector as the numbers given (float32 rounding removed), or None."""
    return None if shares is None else [round(float(x), 6) for x in shares]


def load_agents(
    cfg: TrainConfig,
    ckpt: dict,
    agents: list[str],
    source: str | Path = "checkpoint",
    fixed: FixedNeeds | None = None,
) -> NeedsAgents:
    """Networks of ``agents`` with the checkpoint's weights, built from the config alone
    (no world is built, so a refusal holds no Bullet client). ``fixed`` is applied to the
    team's networks."""
    spaces = observation_spaces(cfg.env, agents)
    team_fixed = {a: fixed for a in TEAM if fixed is not None}
    out = NeedsAgents(spaces, cfg.agent_configs(), agents, fixed=team_fixed)
    for a, net in out.networks.items():
        if a not in ckpt["networks"]:
            raise InputError(f"{source}: its checkpoint holds no network for {a}")
        load_network(net, ckpt["networks"][a], f"{source} ({a})")
    return out


def evaluation_env(
    cfg: TrainConfig, overrides: dict[str, Any] | None, agents: list[str]
) -> EnvConfig:
    """The run's world with ``overrides`` (``--env k=v``) for this evaluation only, refused
    when they change what a network of ``agents`` reads (its observation space)."""
    if not overrides:
        return cfg.env
    try:
        env = apply_overrides(cfg.env, overrides)
    except InputError as err:
        raise InputError(f"--env {err}") from None
    before, after = observation_spaces(cfg.env, agents), observation_spaces(env, agents)
    for a in agents:
        for key, space in before[a].spaces.items():
            new = after[a][key]
            if (new.shape, new.dtype) != (space.shape, space.dtype):  # bounds may change
                raise InputError(
                    f"--env {' '.join(f'{k}={v}' for k, v in overrides.items())}: changes "
                    f"{a}'s observation {key!r} from {space.shape} to {new.shape}, "
                    "which the trained network cannot read; allowed: overrides of the world "
                    "that keep every observation's shape (layouts, speeds, spawns, scenario)"
                )
    return env


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What an evaluation of a run plays, before any episode: the run's config and
    checkpoint, the world, the actors and the scripted target (``None``: a trained target
    plays, the run's own or, in cross-play, ``target_from``'s). Built by
    :func:`prepare_evaluation`; scripts that play the run's episodes their own way (with an
    ``on_step`` hook, say) start from it."""

    cfg: TrainConfig
    """The run's training config."""
    ckpt: dict
    """The run's checkpoint (``checkpoint``: last or best), not ``target_from``'s."""
    env_cfg: EnvConfig
    """The evaluation's world: the run's, with the overrides."""
    actor: Actor
    """Every robot that does not play a scripted policy of the env."""
    scripted: str | None
    """The scripted target policy, or ``None`` when a trained target plays."""
    target_label: str
    """The target, as the evaluation's result names it."""
    fixed: FixedNeeds
    """The share vectors fixed in the team's decision input."""


def prepare_evaluation(
    run: str | Path,
    target: str = "self",
    sampled: bool = False,
    checkpoint: str = "last",
    fix_own: str | Sequence[float] | None = None,
    fix_others: str | Sequence[float] | None = None,
    team: str = "self",
    env_overrides: dict[str, Any] | None = None,
    target_from: str | Path | None = None,
) -> Evaluation:
    """The world and the actors of :func:`evaluate_run` (same arguments), every input
    checked, nothing played."""
    allowed = ("self", *SCRIPTED_TEAMS)
    if team not in allowed:
        raise InputError(f"team: got {team!r}; allowed: one of {allowed}")
    cfg, ckpt = load_run(run, checkpoint)
    fixed = FixedNeeds(parse_shares("fix_own", fix_own), parse_shares("fix_others", fix_others))
    if target_from is not None:
        if team != "self" or target != "self":
            raise InputError(
                f"target_from: plays the run's trained team against {target_from}'s trained "
                f"target; allowed only with team self and target self (got {team!r}, {target!r})"
            )
        env_cfg, actor = _crossplay_actor(
            cfg, ckpt, run, target_from, fixed, sampled, env_overrides
        )
        return Evaluation(
            cfg, ckpt, env_cfg, actor, None, f"{target_from} (trained target, last checkpoint)",
            fixed,
        )  # fmt: skip
    scripted = opponent(cfg, target)
    env_cfg, actor = _run_actor(cfg, ckpt, run, scripted, team, fixed, sampled, env_overrides)
    return Evaluation(
        cfg, ckpt, env_cfg, actor, scripted, scripted or "self (trained target)", fixed
    )


def check_episode_seeds(cfg: TrainConfig, seed: int, episodes: int) -> None:
    """Refuse evaluation episodes (seeds ``seed`` to ``seed + episodes - 1``) that would
    replay the run's first training worlds (``cfg.seed`` to ``cfg.seed + cfg.num_envs - 1``)
    or the validation worlds that picked best.pt (``SELECT_SEED`` on): a score on those is
    not a score on episodes the run never trained or was selected on."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: got {seed!r}; allowed: an integer >= 0")
    used = {
        "training worlds": (cfg.seed, cfg.seed + cfg.num_envs),
        "validation worlds": (SELECT_SEED, SELECT_SEED + cfg.select_episodes),
    }
    for what, (lo, hi) in used.items():
        if seed < hi and lo < seed + episodes:
            raise InputError(
                f"seed: episodes {seed} to {seed + episodes - 1} overlap the run's {what} "
                f"(seeds {lo} to {hi - 1}); allowed: a first seed whose episodes are clear "
                "of them (needsrl evaluate --seed)"
            )


def evaluate_run(
    run: str | Path,
    episodes: int = 100,
    target: str = "self",
    sampled: bool = False,
    num_envs: int = 25,
    seed: int = EVAL_SEED,
    checkpoint: str = "last",
    fix_own: str | Sequence[float] | None = None,
    fix_others: str | Sequence[float] | None = None,
    team: str = "self",
    env_overrides: dict[str, Any] | None = None,
    target_from: str | Path | None = None,
    per_episode: bool = False,
) -> dict[str, Any]:
    """Evaluate a run's team, or its target. ``target``: ``self`` (the run's own target:
    its trained network, or the scripted policy it trained against) or a scripted policy
    name. ``team``: ``self`` (the run's trained team) or a scripted team
    (:data:`SCRIPTED_TEAMS`), which plays the run's trained target: its evasion as a number.
    ``sampled`` draws actions from the policies; otherwise the Gaussian means are used.
    ``checkpoint``: ``last`` or ``best`` (:data:`CHECKPOINTS`). ``fix_own`` / ``fix_others``
    (``"E,R,G"``) fix that share vector in the team's decision input (Fig. 3b / 3a).
    ``env_overrides`` change the world for this evaluation only (unseen layouts, e.g.
    ``{"n_obstacles": 28}``), as long as every observation keeps its shape.
    ``target_from`` (cross-play) plays the run's team against another run's trained target
    (that run's last checkpoint) in this run's world; the target must read this world's
    observations (same shapes), so runs of another scenario may meet. ``per_episode`` adds
    each episode's outcome (:meth:`EpisodeLog.per_episode`) under ``"per_episode"``. The
    episodes are seeds ``seed`` on (:func:`check_episode_seeds`)."""
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InputError(f"episodes: got {episodes!r}; allowed: an integer >= 1")
    plan = prepare_evaluation(
        run,
        target=target,
        sampled=sampled,
        checkpoint=checkpoint,
        fix_own=fix_own,
        fix_others=fix_others,
        team=team,
        env_overrides=env_overrides,
        target_from=target_from,
    )
    check_episode_seeds(plan.cfg, seed, episodes)
    env = VectorTrackingEnv(
        plan.env_cfg, min(num_envs, episodes), target_policy=plan.scripted, autoreset=False
    )
    try:
        log = play_episodes(env, episodes, plan.actor, seed)
    finally:
        env.close()
    return {
        "run": str(run),
        "checkpoint": checkpoint,
        "update": plan.ckpt["counters"]["update"],
        "env_steps": plan.ckpt["counters"]["env_steps"],
        "team": "self (trained team)" if team == "self" else team,
        "target": plan.target_label,
        "target_from": None if target_from is None else str(target_from),
        "actions": "sampled" if sampled else "mean",
        "fix_own": _shares_list(plan.fixed.own),
        "fix_others": _shares_list(plan.fixed.others),
        "env_overrides": dict(env_overrides or {}),
        "seed": seed,
        **log.summary(),
        **({"per_episode": log.per_episode()} if per_episode else {}),
    }


def _run_actor(
    cfg: TrainConfig,
    ckpt: dict,
    run: str | Path,
    scripted: str | None,
    team: str,
    fixed: FixedNeeds,
    sampled: bool,
    env_overrides: dict[str, Any] | None,
) -> tuple[EnvConfig, Actor]:
    """The world and the actors of a run's own evaluation: its networks, with a scripted
    team in place of its own when ``team`` names one."""
    if team != "self":
        if scripted is not None:
            raise InputError(
                f"team: a scripted team ({team}) plays the run's trained target, but this "
                f"evaluation's target is the scripted {scripted!r}; allowed: --target self "
                "with a run whose target learned (or was frozen)"
            )
        if fixed.own is not None or fixed.others is not None:
            raise InputError(
                "fix_own / fix_others: they fix the trained team's inputs; "
                "allowed only with --team self"
            )
    playing = acting_robots(cfg.env, scripted)
    networks = [TARGET] if team != "self" else playing
    env_cfg = evaluation_env(cfg, env_overrides, networks)
    actor: Actor = NetworkActor(load_agents(cfg, ckpt, networks, run, fixed), sampled)
    if team != "self":
        actor = JointActor(ScriptedTeam(team), actor)
    return env_cfg, actor


def _crossplay_actor(
    cfg: TrainConfig,
    ckpt: dict,
    run: str | Path,
    target_from: str | Path,
    fixed: FixedNeeds,
    sampled: bool,
    env_overrides: dict[str, Any] | None,
) -> tuple[EnvConfig, Actor]:
    """The world and the actors of cross-play: this run's team, the other run's target."""
    other_cfg, other_ckpt = load_run(target_from)
    if TARGET not in other_ckpt["networks"]:
        raise InputError(
            f"target_from: {target_from} trained no target network (its target was "
            f"{other_cfg.target!r}); allowed: a run whose target learned or was frozen"
        )
    env_cfg = evaluation_env(cfg, env_overrides, list(TEAM))
    mine = observation_spaces(env_cfg, [TARGET])[TARGET]
    theirs = observation_spaces(other_cfg.env, [TARGET])[TARGET]
    for key, space in theirs.spaces.items():
        if key not in mine.spaces or mine[key].shape != space.shape:
            raise InputError(
                f"target_from: {target_from}'s target reads {key!r} of shape {space.shape}, "
                f"which {run}'s world does not give it; allowed: runs whose target "
                "observations have the same shapes"
            )
    team_agents = load_agents(cfg, ckpt, list(TEAM), run, fixed)
    target_agents = load_agents(other_cfg, other_ckpt, [TARGET], target_from)
    return env_cfg, JointActor(
        NetworkActor(team_agents, sampled), NetworkActor(target_agents, sampled)
    )


def evaluate_scripted(
    team: str | Policy,
    target: str = "evasive",
    episodes: int = 100,
    config: EnvConfig | None = None,
    num_envs: int = 25,
    seed: int = EVAL_SEED,
    per_episode: bool = False,
) -> dict[str, Any]:
    """Baselines on the evaluation worlds: a scripted team (a policy name, ``random``
    for uniform random actions, ``static`` for zero actions, or a team policy instance,
    copied for each world and robot) against a scripted target. ``per_episode`` as in
    :func:`evaluate_run`."""
    if isinstance(team, str) and team not in SCRIPTED_TEAMS:
        raise InputError(f"team: got {team!r}; allowed: one of {SCRIPTED_TEAMS}")
    if target not in TARGET_POLICIES:
        raise InputError(f"target: got {target!r}; allowed: one of {TARGET_POLICIES}")
    env = VectorTrackingEnv(
        config or EnvConfig(), min(num_envs, episodes), target_policy=target, autoreset=False
    )
    try:
        log = play_episodes(env, episodes, ScriptedTeam(team), seed)
    finally:
        env.close()
    name = team if isinstance(team, str) else getattr(team, "name", type(team).__name__)
    out = {"team": name, "target": target, "seed": seed, **log.summary()}
    return {**out, "per_episode": log.per_episode()} if per_episode else out


__all__ = [
    "EVAL_SEED",
    "SCRIPTED_TEAMS",
    "Evaluation",
    "evaluate_run",
    "evaluate_scripted",
    "load_run",
    "prepare_evaluation",
]
