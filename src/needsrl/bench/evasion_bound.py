"""``needsrl bench evasion-bound``: how low any target, even an all-knowing one, can hold a
scripted team's return.

A scripted team such as ``greedy_pursuit`` is a deterministic function of the world state,
and so is the world (Bullet, fixed step): given an episode's start, the whole episode is a
function of the target's action sequence alone. So for each evaluation episode this search
looks for the target action sequence that minimises the team's return, with every privilege
a learned target lacks: it knows the layout, the team's policy and the future. Whatever it
finds is an upper bound on the lowest team return any target can hold that team to on that
episode; if the bound sits above a bar, no target policy, with any sensing, meets it there.

The search is the cross-entropy method over open-loop sequences ``[T, 2]``: candidates are
the current mean plus Gaussian noise held for ``hold`` steps (smooth manoeuvres, a smaller
search), the best ``elite`` fraction sets the next mean and spread, and the best sequence
found so far always stays in the population. The scripted targets' own action sequences on
the episode (recorded closed-loop, then replayed open-loop to the same return) are played
first, so the bound is never worse than the best script.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from needsrl.bench.env_bench import machine
from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import ScriptedTeam
from needsrl.experiments.evaluate import EVAL_SEED
from needsrl.experiments.stats import mean_interval
from needsrl.policies import TEAM_POLICIES
from needsrl.world.config import ROBOTS, TARGET, TEAM, UGV, EnvConfig

SCRIPTS = ("evasive", "flee", "to_destination", "random_walk")
"""Scripted targets whose sequences seed the search (and are reported beside it)."""


@dataclass(frozen=True)
class Rollouts:
    """Outcomes of ``P`` target sequences on one episode, one entry per sequence."""

    team_return: np.ndarray
    returns: dict[str, np.ndarray]
    """Per team robot."""
    target_return: np.ndarray
    """The target's own return (Eq. 7), which its PPO maximises; not only ``-team_return``."""
    success: np.ndarray
    ugv_in_view: np.ndarray
    """Fraction of steps in which the UGV saw the target."""
    contact_steps: dict[str, np.ndarray]
    """Per robot, the steps in which its existence need (Eq. 1) was violated: a hazard,
    obstacle or robot, closer than the collision distance."""

    def pick(self, index: int) -> Rollouts:
        """The outcome of sequence ``index`` alone (entries of length 1)."""
        one = slice(index, index + 1)
        return Rollouts(
            team_return=self.team_return[one],
            returns={a: r[one] for a, r in self.returns.items()},
            target_return=self.target_return[one],
            success=self.success[one],
            ugv_in_view=self.ugv_in_view[one],
            contact_steps={a: c[one] for a, c in self.contact_steps.items()},
        )


def _episode_env(config: EnvConfig, worlds: int, seed: int) -> tuple[VectorTrackingEnv, dict]:
    """An env of ``worlds`` worlds (target acting) and the start of episode ``seed``."""
    env = VectorTrackingEnv(config, worlds, target_policy=None, autoreset=False)
    env.reset(seed=seed)
    return env, env.episode_starts()[0]


def play_sequences(
    env: VectorTrackingEnv, start: dict, team: str, sequences: np.ndarray
) -> Rollouts:
    """Play target action sequences ``[P, T, 2]`` (``P`` = the env's worlds) from ``start``
    against a scripted team; every world replays the same episode start."""
    n, steps = env.num_envs, env.config.max_steps
    if sequences.shape != (n, steps, 2):
        raise InputError(f"sequences: got shape {sequences.shape}; expected {(n, steps, 2)}")
    obs, _ = env.replay_episode_starts([start] * n)
    actor = ScriptedTeam(team)
    actor.reset(env, 0)  # scripted team policies draw nothing at random (checked by a test)
    totals = {a: np.zeros(n) for a in (*TEAM, TARGET)}
    contacts = {a: np.zeros(n) for a in totals}
    seen = np.zeros(n)
    for t in range(steps):
        actions = actor(obs)
        actions[TARGET] = sequences[:, t]
        obs, rewards, _, _, infos = env.step(actions)
        for a in totals:
            totals[a] += rewards[a]
            contacts[a] += infos[a]["needs"][:, 0] < 0
        seen += infos[UGV]["in_view"]
    final = infos["final_info"][TEAM[0]]
    return Rollouts(
        team_return=sum(totals[a] for a in TEAM),
        returns={a: totals[a] for a in TEAM},
        target_return=totals[TARGET],
        success=np.asarray(final["success"], bool),
        ugv_in_view=seen / steps,
        contact_steps=contacts,
    )


def record_script(config: EnvConfig, seed: int, team: str, target: str) -> np.ndarray:
    """The actions ``[T, 2]`` a scripted target takes, closed-loop, in episode ``seed``."""
    env = VectorTrackingEnv(config, 1, target_policy=target, autoreset=False)
    try:
        obs, _ = env.reset(seed=seed)
        actor = ScriptedTeam(team)
        actor.reset(env, 0)
        out = np.zeros((config.max_steps, 2))
        for t in range(config.max_steps):
            obs, *_ = env.step(actor(obs))
            out[t] = env.applied_actions()[0, ROBOTS.index(TARGET)]
        return out
    finally:
        env.close()


@dataclass(frozen=True)
class EpisodeBound:
    """One episode: each script's team return and the lowest the search found."""

    seed: int
    scripts: dict[str, float]
    script_targets: dict[str, float]
    """Each script's own return as the target (Eq. 7)."""
    script_contacts: dict[str, float]
    """Each script's UGV contact steps."""
    bound: Rollouts
    """The best sequence's outcome (entries of length 1)."""
    sequence: np.ndarray


def search_episode(
    config: EnvConfig,
    seed: int,
    team: str = "greedy_pursuit",
    population: int = 64,
    iterations: int = 25,
    hold: int = 10,
    elite: float = 0.125,
    rng_seed: int = 0,
    contact_free: bool = False,
) -> EpisodeBound:
    """Cross-entropy search for the target sequence of lowest team return in one episode.

    ``contact_free`` ranks first by the target's contact steps (its existence need, Eq. 1,
    violated), then by team return: the lowest return of a target that never comes closer
    than the collision distance to a robot or an obstacle, where it can (it may start so).

    The search starts broad (mean 0, spread 1: any heading at any speed); starting at a
    script's sequence instead stays near it (measured: no gain over 15 iterations).
    """
    if team not in TEAM_POLICIES:
        raise InputError(f"team: got {team!r}; allowed: one of {TEAM_POLICIES}")
    for name, value, low in (
        ("population", population, len(SCRIPTS)),
        ("iterations", iterations, 1),
        ("hold", hold, 1),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(f"{name}: got {value!r}; allowed: an integer >= {low}")
    if not 0 < elite < 1:
        raise InputError(f"elite: got {elite!r}; allowed: a fraction in (0, 1)")
    steps = config.max_steps
    rng = np.random.default_rng([rng_seed, seed])
    scripted = np.stack([record_script(config, seed, team, s) for s in SCRIPTS])
    env, start = _episode_env(config, population, seed)
    try:
        padded = np.concatenate([scripted, np.repeat(scripted[:1], population - len(SCRIPTS), 0)])
        played = play_sequences(env, start, team, padded)
        first = played.team_return[: len(SCRIPTS)]
        scripts = {s: float(first[i]) for i, s in enumerate(SCRIPTS)}
        script_targets = {s: float(played.target_return[i]) for i, s in enumerate(SCRIPTS)}

        def score(out: Rollouts) -> np.ndarray:
            penalty = out.contact_steps[TARGET] * 1e4 if contact_free else 0.0
            return out.team_return + penalty

        first_score = score(played)[: len(SCRIPTS)]
        best, best_seq = float(first_score.min()), scripted[int(first_score.argmin())]
        mean, spread = np.zeros((steps, 2)), np.ones((steps, 2))
        knots = -(-steps // hold)
        n_elite = max(2, int(round(elite * population)))
        for _ in range(iterations):
            noise = np.repeat(rng.standard_normal((population, knots, 2)), hold, axis=1)
            cand = np.clip(mean + spread * noise[:, :steps], -1.0, 1.0)
            cand[0] = best_seq  # elitism: the best so far is never lost
            scores = score(play_sequences(env, start, team, cand))
            order = np.argsort(scores, kind="stable")
            if scores[order[0]] < best:
                best, best_seq = float(scores[order[0]]), cand[order[0]].copy()
            elites = cand[order[:n_elite]]
            mean, spread = elites.mean(0), np.maximum(elites.std(0), 0.05)
        final = play_sequences(env, start, team, np.repeat(best_seq[None], population, 0))
    finally:
        env.close()
    return EpisodeBound(
        seed=seed,
        scripts=scripts,
        script_targets=script_targets,
        script_contacts={s: float(played.contact_steps[UGV][i]) for i, s in enumerate(SCRIPTS)},
        bound=final.pick(0),
        sequence=best_seq,
    )


def run_evasion_bound(
    episodes: int = 20,
    scenario: str = "paper",
    team: str = "greedy_pursuit",
    population: int = 64,
    iterations: int = 25,
    contact_free: bool = False,
) -> str:
    """The bound over the first ``episodes`` evaluation episodes, as a markdown report."""
    config = EnvConfig.preset(scenario)
    rows = [
        search_episode(
            config, EVAL_SEED + e, team, population, iterations, contact_free=contact_free
        )
        for e in tqdm(range(episodes), desc="episodes searched", unit="episode")
    ]
    bound = np.array([r.bound.team_return[0] for r in rows])
    search = "search (all-knowing, open-loop" + (", contact-free)" if contact_free else ")")
    lines = [
        f"Machine: {machine()}",
        "",
        f"Scenario {scenario}, team {team}, evaluation episodes {EVAL_SEED:,} to "
        f"{EVAL_SEED + episodes - 1:,}; cross-entropy search, population {population}, "
        f"{iterations} iterations ({population * iterations * config.max_steps:,} env-steps "
        "per episode). Means over episodes; the team return with a 95% t interval.",
        "",
        "| target | team return | the target's own return | UGV contact steps |",
        "|---|---:|---:|---:|",
    ]
    for s in SCRIPTS:
        team_r = np.array([r.scripts[s] for r in rows])
        own = np.mean([r.script_targets[s] for r in rows])
        contact = np.mean([r.script_contacts[s] for r in rows])
        lines.append(f"| {s} | {mean_interval(team_r, digits=1)} | {own:.1f} | {contact:.1f} |")
    b = [r.bound for r in rows]
    own = np.mean([x.target_return[0] for x in b])
    contact = np.mean([x.contact_steps[UGV][0] for x in b])
    lines.append(f"| {search} | {mean_interval(bound, digits=1)} | {own:.1f} | {contact:.1f} |")
    half = np.array([r.scripts["evasive"] for r in rows]) / 2
    lines += [
        "",
        f"Episodes whose bound meets half of evasive's return there: "
        f"{int((bound <= half).sum())} of {episodes}; half of evasive's mean: {half.mean():.1f}.",
        "The bound's return per robot: "
        + ", ".join(f"{a} {np.mean([x.returns[a][0] for x in b]):.1f}" for a in TEAM)
        + f"; success {np.mean([x.success[0] for x in b]):.2f}; the UGV sees the target in "
        f"{np.mean([x.ugv_in_view[0] for x in b]):.1%} of the steps; the target's own contact "
        f"steps {np.mean([x.contact_steps[TARGET][0] for x in b]):.1f}.",
    ]
    return "\n".join(lines)


__all__ = ["SCRIPTS", "play_sequences", "record_script", "run_evasion_bound", "search_episode"]
