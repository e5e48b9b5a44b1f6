"""Why a team loses the target where obstacles block sight (issue 9): in each failed
episode, the first step at which no team robot sees the target, told apart as beyond the
UAV's range or within it but behind a block (``occluded``), with the UAV's horizontal
distance to the target then and while it tracks, how far it trails the target along the
target's heading, how far the target turned over the last three steps, and the UAV's
distance to its teammate (Eq. 2's relatedness grows as it shrinks). Each run's team (last
checkpoint, mean actions) and the scripted ``greedy_pursuit`` team play ``evasive`` on the evaluation
episodes of the last run's world. Usage: ``python scripts/sight_loss.py RUN [RUN ...]
[--episodes 100]``; prints a markdown table."""

from __future__ import annotations

import argparse
import sys
from collections import Counter, deque
from pathlib import Path

import numpy as np

from needsrl.configs import InputError
from needsrl.env.vector import VectorTrackingEnv
from needsrl.experiments.episodes import Actor, ScriptedTeam, play_episodes
from needsrl.experiments.evaluate import EVAL_SEED, prepare_evaluation
from needsrl.world.config import ROBOTS, TARGET, UAV, UGV, EnvConfig

WORLDS = 25
"""Worlds side by side (fewer when fewer episodes are asked for)."""
TURN_STEPS = 3
"""Steps over which the target's turn is measured."""


def sight_loss(env_cfg: EnvConfig, actor: Actor, episodes: int) -> dict:
    """Success, team return, and the first loss of sight of each failed episode."""
    # every world plays whole batches, all of them counted: the hook sees every world
    worlds = min(WORLDS, episodes)
    assert episodes % worlds == 0, "checked in main()"
    env = VectorTrackingEnv(env_cfg, worlds, target_policy="evasive", autoreset=False)
    lost = np.zeros(worlds, bool)
    causes: Counter[str] = Counter()
    at_loss, steps_at_loss, tracking = [], [], []
    # each measure at the first loss of an episode and over the steps the team tracks
    measures = {m: {"loss": [], "tracking": []} for m in ("trail", "turn", "mate")}
    headings: deque[np.ndarray] = deque(maxlen=TURN_STEPS)  # the target's, steps before

    def hook(_env, _rewards, infos) -> None:
        step = infos[UAV]["step"]
        lost[step == 1] = False  # a new episode in that world
        tracked = infos[UAV]["tracked"]
        states = [env.world_state(b) for b in range(worlds)]  # in-process (workers=0)
        pos = {r: np.array([s.positions[r] for s in states]) for r in ROBOTS}
        offset = pos[TARGET] - pos[UAV]
        d = np.hypot(*offset.T)
        h = np.array([s.headings[TARGET] for s in states])
        # > 0: the UAV is behind the target along the target's direction of motion
        behind = (offset * np.stack([np.cos(h), np.sin(h)], -1)).sum(-1)
        turned = np.full(worlds, np.nan)  # only where all TURN_STEPS lie in this episode
        if len(headings) == TURN_STEPS:
            angle = np.degrees(np.abs((h - headings[0] + np.pi) % (2 * np.pi) - np.pi))
            turned = np.where(step > TURN_STEPS, angle, np.nan)
        headings.append(h)
        to_mate = np.hypot(*(pos[UGV] - pos[UAV]).T)
        now = {"trail": behind, "turn": turned, "mate": to_mate}
        tracking.extend(d[tracked].tolist())
        for m, values in now.items():
            measures[m]["tracking"].extend(values[tracked].tolist())
        for b in np.flatnonzero(~tracked & ~lost):
            lost[b] = True
            far = d[b] > env_cfg.uav.obs_range
            # within range, the UAV's camera misses the target only behind a block (occluded)
            blocked = env_cfg.occluded and not states[b].sees_target[UAV]
            causes["beyond range" if far else "behind a block" if blocked else "other"] += 1
            at_loss.append(d[b])
            steps_at_loss.append(step[b])
            for m, values in now.items():
                measures[m]["loss"].append(values[b])

    try:
        summary = play_episodes(env, episodes, actor, EVAL_SEED, on_step=hook).summary()
    finally:
        env.close()
    return {**summary, "causes": causes, "at_loss": at_loss, "steps": steps_at_loss,
            "tracking": tracking, **measures}  # fmt: skip


def row(name: str, s: dict) -> str:
    failed = sum(s["causes"].values())
    causes = " / ".join(str(s["causes"][c]) for c in ("behind a block", "beyond range", "other"))
    loss = "-" if not failed else f"{np.median(s['steps']):.0f} / {np.median(s['at_loss']):.2f}"
    spread = "-"  # a team that never tracked
    if s["tracking"]:
        lo, mid, hi = np.percentile(s["tracking"], [10, 50, 90])
        spread = f"{mid:.2f} [{lo:.2f}, {hi:.2f}]"
    return (
        f"| {name} | {s['success_rate']:.2f} | {s['team_return']:.1f} | {failed} | {causes} | "
        f"{loss} | {spread} | {_pair(s['trail'], '.2f')} | {_pair(s['turn'], '.0f')} | "
        f"{_pair(s['mate'], '.2f')} |"
    )


def _pair(values: dict[str, list], fmt: str) -> str:
    """Medians at the loss / while tracking ("-" where there is none)."""
    out = []
    for key in ("loss", "tracking"):
        v = np.asarray(values[key], float)
        out.append("-" if np.isnan(v).all() else format(np.nanmedian(v), fmt))
    return " / ".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    if args.episodes < 1 or (args.episodes > WORLDS and args.episodes % WORLDS):
        parser.error(
            f"--episodes: got {args.episodes}; allowed: 1 to {WORLDS}, or a multiple of "
            f"{WORLDS} (each batch of {WORLDS} worlds is counted whole)"
        )
    try:  # every run's networks first: a record (no checkpoint) is refused before any episode
        plans = [(run, prepare_evaluation(run, target="evasive")) for run in args.runs]
    except InputError as err:
        sys.exit(f"sight_loss.py: error: {err}")
    print(
        f"Team vs `evasive`, {args.episodes} evaluation episodes (seeds from {EVAL_SEED:,}), "
        "mean actions, last checkpoints. A failed episode's first loss of sight: behind a "
        "block (within the UAV's range) / beyond range / other; its step and the UAV's "
        "horizontal distance to the target then (medians); the same distance over the steps "
        "the team tracks: median [10th, 90th percentile], m. How far the UAV trails the "
        "target along the target's heading (m; below zero: ahead of it) and how far the "
        f"target turned over the last {TURN_STEPS} steps (degrees): medians at the loss / "
        "while tracking. The UAV's horizontal distance to the UGV (m): medians at the loss / "
        "while tracking.\n"
    )
    print("| team | success | team return | failed | behind a block / beyond range / other "
          "| loss: step / distance | distance while tracking | trail: loss / tracking "
          "| target's turn: loss / tracking | UAV to UGV: loss / tracking |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for run, plan in plans:
        env_cfg = plan.env_cfg
        print(row(str(run), sight_loss(env_cfg, plan.actor, args.episodes)))
    print(row("greedy_pursuit", sight_loss(env_cfg, ScriptedTeam("greedy_pursuit"), args.episodes)))


if __name__ == "__main__":
    main()
