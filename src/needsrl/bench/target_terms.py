"""``needsrl bench target-terms``: where a target's Eq. 7 return goes against a scripted team.

Eq. 7 is ``r_T = -(r_A + r_G) + mu_3 N_E_T + gamma_3 N_R_T + epsilon_3 N_G_T``; this splits
each episode's return of the target into those four sums, for the scripted targets and for
each run's learned target, all against the same scripted team (``greedy_pursuit`` by
default) on the evaluation episodes. A target that evades well keeps the first term near 0;
one that keeps clear of hazards and reaches its destination keeps the last two near 0 and
above. The split shows which part of its objective a learned target fails at. With
``team="self"`` (``--team self``) each run's own learned team plays instead, against the
run's target and then against the scripted targets of ``SCRIPTED_TARGETS``: whether a script would have done
better, by the target's own Eq. 7, against the very team the learned target trained with.
In a world with ``target_zero_sum: tracking`` the first term is the negated sum of the
team's growth terms only, as in the reward the env gives the target; with ``none``, 0.
With ``reward="paper"`` (``--reward paper``) every target is scored by the paper's Eq. 7
instead (the default need weights and ``target_zero_sum: total``), whatever reward its run
trained on: the world it plays in, and so what it observes, stay its run's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from needsrl.bench.env_bench import machine
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import JointActor, NetworkActor, ScriptedTeam, play_episodes
from needsrl.experiments.evaluate import EVAL_SEED, SCRIPTED_TEAMS, load_agents, load_run
from needsrl.experiments.stats import mean_interval
from needsrl.needs.erg import zero_sum_term
from needsrl.world.config import ROBOTS, TARGET, TEAM, UGV, EnvConfig

TERMS = ("-team return", "mu N_E (existence)", "gamma N_R (relatedness)", "epsilon N_G (growth)")
"""Eq. 7's four terms, in order."""
SHARES = ("steps near a hazard", "steps beside the UGV", "action at the box's edge")
"""Per episode, the fraction of steps with a hazard within the collision distance of the
target (N_E < 0: walls, obstacles or robots), with the UGV among them (the contact that
Eq. 1 charges both robots for), and of the target's applied action components at the
action box's edge (|a| >= 0.99: full speed on that axis)."""
SPREAD = "action spread"
"""Per episode, the standard deviation of the target's applied actions over its steps
(mean over the two axes): 0 for a target that does the same thing whatever it sees."""
SLOPE = "tanh slope at the mean"
"""Per episode, the mean over steps and axes of ``1 - a**2`` for the applied mean action
``a``: for a network whose mean is ``tanh(z)`` this is ``dtanh/dz``, the share of the
gradient that reaches the mean (1 at the centre, ~0 when saturated); shown for such
networks only."""
SCRIPTED_TARGETS = ("evasive", "to_destination", "random_walk")
"""The scripts a target's play is compared with (BENCHMARKS' issue 9 tables were measured
with these three; ``flee`` and ``hide`` are not among them)."""
REWARDS = ("run", "paper")
"""What a learned target is scored by (``run_target_terms``'s ``reward``)."""


def episode_terms(
    env: VectorTrackingEnv, actor, episodes: int, scoring: EnvConfig | None = None
) -> np.ndarray:
    """``[episodes, 9]``: each episode's sum of every term of the target's Eq. 7 return
    (:data:`TERMS`), the step fractions of :data:`SHARES`, :data:`SPREAD`, then
    :data:`SLOPE` (meaningful for mean actions of a tanh-mean network only). The need
    weights and ``target_zero_sum`` of the terms are ``scoring``'s (default: the env's)."""
    config = env.config
    score = scoring or config
    weights = np.asarray(score.target.need_weights, dtype=np.float64)
    team_weights = np.array([score.uav.need_weights, score.ugv.need_weights])
    contact = config.ugv.radius + config.target.radius + config.collision_distance
    per_batch: list[np.ndarray] = []
    totals = np.zeros((env.num_envs, 7))
    actions: list[np.ndarray] = []  # the target's, [N, 2] per step of the current batch

    def on_step(e: VectorTrackingEnv, rewards: dict, infos: dict) -> None:
        for b in range(e.num_envs):
            robots = e.robot_needs(b)
            team = float(  # what the env's target reward negates
                zero_sum_term(
                    np.array([robots[a]["reward"] for a in TEAM]),
                    np.array([robots[a]["needs"] for a in TEAM]),
                    team_weights,
                    score.target_zero_sum,
                )
            )
            needs = robots[TARGET]["needs"]
            pos = e.world_state(b).positions
            beside = float(np.hypot(*(pos[UGV] - pos[TARGET])) < contact)
            totals[b] += np.concatenate([[-team], needs * weights, [needs[0] < 0, beside, 0]])
        applied = e.applied_actions()[:, ROBOTS.index(TARGET)]
        totals[:, 6] += (np.abs(applied) >= 0.99).mean(-1)
        actions.append(applied)
        steps[0] += 1
        if steps[0] == config.max_steps:  # a batch ends: keep its episodes, start afresh
            totals[:, 4:] /= config.max_steps
            spread = np.stack(actions).std(0).mean(-1)  # [N]
            slope = (1.0 - np.stack(actions) ** 2).mean((0, 2))  # [N]
            per_batch.append(np.concatenate([totals, spread[:, None], slope[:, None]], 1))
            totals[:] = 0.0
            actions.clear()
            steps[0] = 0

    steps = [0]
    play_episodes(env, episodes, actor, EVAL_SEED, on_step=on_step)
    return np.concatenate(per_batch)[:episodes]


def _row(name: str, terms: np.ndarray, tanh_mean: bool = False) -> str:
    cells = [mean_interval(terms[:, k], digits=1) for k in range(4)]
    cells += [mean_interval(terms[:, k], digits=2) for k in (4, 5, 6, 7)]
    cells.append(mean_interval(terms[:, 8], digits=2) if tanh_mean else "–")
    total = mean_interval(terms[:, :4].sum(1), digits=1)
    return f"| {name} | {total} | " + " | ".join(cells) + " |"


def run_target_terms(
    runs: list[Path],
    episodes: int = 25,
    team: str = "greedy_pursuit",
    num_envs: int = 25,
    reward: str = "run",
) -> str:
    """The markdown report: per target, the mean of each term over episodes, with a 95%
    t interval over episodes. ``team``: a scripted team, which meets the scripted
    targets in the default world and each run's learned target in its run's; or ``self``,
    each run's own learned team, which meets its run's target and then each of
    ``SCRIPTED_TARGETS`` in its run's world (is the learned target's play a best response to the team it trained
    against, or would a script do better by the target's own Eq. 7 against that team?).
    ``reward``: ``run``, each run's target scored by the reward it trained on, or ``paper``,
    by the paper's Eq. 7 (default weights, ``target_zero_sum: total``)."""
    allowed = ("self", *SCRIPTED_TEAMS)
    if team not in allowed:
        raise InputError(f"--team: got {team!r}; allowed: one of {allowed}")
    if reward not in REWARDS:
        raise InputError(f"--reward: got {reward!r}; allowed: one of {REWARDS}")
    scoring = EnvConfig() if reward == "paper" else None
    by = "the paper's Eq. 7 (default weights)" if scoring else "each run's own reward"
    scripted_team = team != "self"
    who = f"the scripted `{team}` team" if scripted_team else "each run's own learned team"
    lines = [
        f"Machine: {machine()}",
        "",
        f"Against {who}, {episodes} evaluation episodes (seeds from {EVAL_SEED:,}), mean actions; per "
        f"episode, the sum of each term of the target's Eq. 7 return, scored by {by}; mean "
        "[95% t interval over episodes].",
        "",
        "| target | Eq. 7 return | " + " | ".join((*TERMS, *SHARES, SPREAD, SLOPE)) + " |",
        "|---|---:|" + "---:|" * (len(TERMS) + len(SHARES) + 2),
    ]
    worlds = min(num_envs, episodes)

    def play(config: EnvConfig, actor, scripted: str | None = None) -> np.ndarray:
        env = VectorTrackingEnv(config, worlds, target_policy=scripted, autoreset=False)
        try:
            return episode_terms(env, actor, episodes, scoring)
        finally:
            env.close()

    if scripted_team:
        for name in SCRIPTED_TARGETS:
            lines.append(_row(f"`{name}` (scripted)", play(EnvConfig(), ScriptedTeam(team), name)))
    for run in runs:
        cfg, ckpt = load_run(run)
        label = f"{Path(run).name} ({ckpt['counters']['env_steps']:,} env-steps)"
        robots = [TARGET] if scripted_team else [*TEAM, TARGET]
        learned = NetworkActor(load_agents(cfg, ckpt, robots, run))
        actor = JointActor(ScriptedTeam(team), learned) if scripted_team else learned
        tanh_mean = cfg.target_agent.actor_mean == "tanh"
        lines.append(_row(label, play(cfg.env, actor), tanh_mean))
        if not scripted_team:  # the same networks: a scripted target's env has no target_0
            for name in SCRIPTED_TARGETS:
                terms = play(cfg.env, learned, name)
                lines.append(_row(f"`{name}` (scripted) vs {Path(run).name}'s team", terms))
    return "\n".join(lines)
