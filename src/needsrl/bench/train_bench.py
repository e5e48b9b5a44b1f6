"""``needsrl bench train`` and ``needsrl bench learn``: training speed, latency, learning.

* ``train``: end-to-end training throughput with the default config (three learning robots:
  environment, batched inference and PPO updates), where the time goes, and the batch-1
  decision latency of each robot's network.
* ``learn``: a default-config run of at most ``minutes`` minutes, then its team against the
  scripted ``evasive`` target over 100 evaluation episodes, beside a random, a static and the
  scripted ``greedy_pursuit`` team on the same episodes, and the learning curve.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.bench.env_bench import bench_simple_tag, machine
from needsrl.configs import apply_overrides
from needsrl.env.vector import VectorTrackingEnv
from needsrl.training.config import TrainConfig
from needsrl.training.trainer import Trainer


def _ms(call, repeats: int) -> float:
    """Milliseconds per call of ``call()`` over ``repeats`` calls, after a warm-up."""
    for _ in range(min(200, repeats)):
        call()
    t0 = time.perf_counter()
    for _ in range(repeats):
        call()
    return (time.perf_counter() - t0) / repeats * 1e3


def latency(cfg: TrainConfig, repeats: int = 2000) -> dict[str, float]:
    """Milliseconds per batch-1 decision: each robot's torch ``act`` (1 thread) and NumPy
    ``encode`` + ``decide`` pair, and the whole team step with the same-step exchange."""
    from needsrl.agents.numpy_policy import NumpyPolicy, TeamPolicy

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    env = VectorTrackingEnv(cfg.env, 1)
    obs, _ = env.reset(seed=0)
    names = env.possible_agents
    agents = NeedsAgents({a: env.observation_space(a) for a in names}, cfg.agent_configs(), names)
    t_obs = {a: to_torch(o) for a, o in obs.items()}
    states, starts = agents.initial_states(1), torch.zeros(1)
    out = {}
    with torch.inference_mode():
        for a in names:
            out[f"{a}, torch act (sample, log-prob, value)"] = _ms(
                lambda a=a: agents.act(t_obs, states, starts, agents=[a]), repeats
            )
        out["all three, torch, with the exchange"] = _ms(
            lambda: agents.act(t_obs, states, starts), repeats
        )
    policies = {
        a: NumpyPolicy(
            agents.networks[a], {k: s.shape for k, s in env.observation_space(a).spaces.items()}
        )
        for a in names
    }
    one = {a: {k: v[0] for k, v in obs[a].items()} for a in names}
    mate = np.full(3, 1 / 3, np.float32)
    for a, policy in policies.items():
        state = policy.initial_state()
        link = float(one[a]["comm"][0]) if "comm" in one[a] else 0.0

        def pair(policy: NumpyPolicy = policy, a: str = a, state=state, link=link) -> None:
            features, _, prediction = policy.encode(one[a], state)
            policy.decide(features, prediction, one[a]["own_needs"][3:6], mate, link)

        out[f"{a}, NumPy encode + decide (mean action)"] = _ms(pair, repeats)
    team = TeamPolicy(policies)
    out["all three, NumPy TeamPolicy, with the exchange"] = _ms(lambda: team(one), repeats)
    try:  # the ONNX path, when the onnx extra is installed
        import json

        from needsrl.deploy.export import MANIFEST, export_networks
        from needsrl.deploy.onnx_team import OnnxTeam

        folder = Path(tempfile.mkdtemp(prefix="needsrl-onnx-"))
        spaces = {a: env.observation_space(a) for a in names}
        entries = export_networks(agents, spaces, folder)
        (folder / MANIFEST).write_text(json.dumps({"agents": entries}))
        onnx_team = OnnxTeam(folder)
        onnx_team.reset(1)
        out["all three, onnxruntime OnnxTeam, with the exchange"] = _ms(
            lambda: onnx_team.step(obs), repeats
        )
        shutil.rmtree(folder, ignore_errors=True)
    except ImportError:  # said, not hidden: the row shows the extra is missing
        out["all three, onnxruntime OnnxTeam (onnx extra missing)"] = float("nan")
    env.close()
    torch.set_num_threads(threads)
    return out


def _timed_updates(cfg: TrainConfig, updates: int) -> list[dict[str, float]]:
    """The metrics of ``updates`` updates of ``cfg`` after one warm-up update."""
    out = Path(tempfile.mkdtemp(prefix="needsrl-bench-"))
    try:
        warm = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update * (updates + 1)})
        with Trainer(warm, out) as trainer:
            history = trainer.run(progress=False)[1:]
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return history


def _seconds(cfg: TrainConfig, history: list[dict[str, float]]) -> float:
    return sum(cfg.env_steps_per_update / h["charts/SPS"] for h in history)


def run_train_bench(updates: int = 8, scenario: str = "paper") -> str:
    """Throughput of ``updates`` default-config updates in ``scenario`` after one warm-up
    update, beside the same with a quarter of the worlds sparring against the scripted team,
    and with the worlds in one subprocess per core (``env_workers``), in one run."""
    cfg = apply_overrides(TrainConfig(), {"env.scenario": scenario})
    history = _timed_updates(cfg, updates)
    before = _timed_updates(apply_overrides(cfg, {"target_sparring_fraction": 0.25}), updates)
    # In-process and subprocess worlds in turn, half the updates each time: a drift of the
    # machine's speed during the bench falls on both alike.
    cores = min(os.cpu_count() or 1, cfg.num_envs)
    split = apply_overrides(cfg, {"env_workers": cores})
    half = max(updates // 2, 1)
    pairs = [(_timed_updates(cfg, half), _timed_updates(split, half)) for _ in range(2)]
    t_in = sum(_seconds(cfg, a) for a, _ in pairs)
    t_split = sum(_seconds(cfg, b) for _, b in pairs)
    env_s = sum(h["perf/env_seconds"] for h in history)
    inf_s = sum(h["perf/inference_seconds"] for h in history)
    spar_s = sum(h["perf/sparring_seconds"] for h in history)
    upd_s = sum(h["perf/update_seconds"] for h in history)
    total, total_before = _seconds(cfg, history), _seconds(cfg, before)
    steps = cfg.env_steps_per_update * len(history)
    robots = 3
    lat = latency(cfg)
    # This machine's speed drifts between sessions (up to 2.5x); a fixed workload measured
    # in the same run lets figures from different runs be compared.
    tag = bench_simple_tag(5.0)  # InputError (install the bench extra) when mpe2 is missing
    yardstick = f"{tag.name} in the same run: {tag.per_second:,.0f} env-steps/s"
    lines = [
        f"Machine: {machine()}; torch {torch.__version__}, {cfg.torch_threads} threads",
        "",
        f"Default config in `{scenario}`: {cfg.num_envs} worlds x {cfg.rollout_steps} steps per update, "
        f"{cfg.epochs} epochs x {cfg.minibatches} minibatches of {cfg.seq_len}-step sequences, "
        f"3 learning robots, {cfg.sparring_worlds} of the worlds sparring against "
        f"{cfg.sparring_policy} and {cfg.target_sparring_worlds} against the "
        f"{cfg.target_sparring_policy} team, parallel_updates={cfg.parallel_updates}; "
        f"{len(history)} updates after a warm-up.",
        "",
        "| | value |",
        "|---|---:|",
        f"| env-steps | {steps} |",
        f"| seconds | {total:.1f} |",
        f"| env-steps/s | {steps / total:,.0f} |",
        f"| **agent-steps/s** (robots x env-steps / s) | **{robots * steps / total:,.0f}** |",
        f"| time in the environment | {env_s / total:.0%} |",
        f"| time in inference (3 networks, batched) | {inf_s / total:.0%} |",
        f"| time in the sparring worlds' scripted sides ({cfg.sparring_worlds} + "
        f"{cfg.target_sparring_worlds} worlds) | {spar_s / total:.0%} |",
        f"| time in PPO updates (3 robots) | {upd_s / total:.0%} |",
        f"| agent-steps/s with target_sparring_fraction=0.25 (intercept), same run | "
        f"{robots * steps / total_before:,.0f} |",
        f"| with / without target sparring | {total / total_before:.2f} |",
        f"| env-steps/s, worlds in this process / in {cores} subprocesses (`env_workers="
        f"{cores}`), {2 * half} updates each, in turn | {2 * half * cfg.env_steps_per_update / t_in:,.0f}"
        f" / {2 * half * cfg.env_steps_per_update / t_split:,.0f} |",
        f"| **subprocess / in-process worlds (throughput)** | **{t_in / t_split:.2f}** |",
        "",
        f"Machine-speed yardstick: {yardstick}.",
        "",
        "Batch-1 decision latency (ms per call, 1 thread):",
        "",
        "| network | ms |",
        "|---|---:|",
    ]
    lines += [f"| {a} | {ms:.3f} |" for a, ms in lat.items()]
    return "\n".join(lines)


def run_learn_bench(
    minutes: float = 30.0,
    out: str | Path = "runs/bench-learn",
    episodes: int = 100,
    env_steps: int | None = None,
    scenario: str = "paper",
) -> str:
    """Train the default config for at most ``minutes`` (or exactly ``env_steps``, a budget
    that does not depend on the machine's speed) in ``scenario``, then evaluate against
    ``evasive``."""
    from needsrl.experiments.evaluate import CHECKPOINTS, evaluate_run, evaluate_scripted
    from needsrl.training.logger import read_metrics

    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    budget = {"max_minutes": minutes, "total_env_steps": 10**9}
    if env_steps is not None:
        budget = {"max_minutes": None, "total_env_steps": env_steps}
    cfg = apply_overrides(TrainConfig(), {**budget, "env.scenario": scenario})
    t0 = time.perf_counter()
    with Trainer(cfg, out) as trainer:
        trainer.run(progress=False)
    wall = time.perf_counter() - t0
    learned = [
        evaluate_run(out, episodes, "evasive", sampled=s, checkpoint=c)
        for c in ("last", "best")
        if (out / CHECKPOINTS[c]).is_file()
        for s in (False, True)
    ]
    base = [
        evaluate_scripted(t, "evasive", episodes, cfg.env)
        for t in ("random", "static", "greedy_pursuit")
    ]
    curve = plot_curve(read_metrics(out), out / "learning_curve.png")
    names = {"last": "last checkpoint", "best": "best.pt"}
    rows = [
        f"| learned team ({names[r['checkpoint']]}, update {r['update']}), {r['actions']} actions "
        f"| {r['success_rate']:.2f} | {r['tracked_fraction']:.3f} | {r['team_return']:.1f} |"
        for r in learned
    ]
    rows += [
        f"| {b['team']} team | {b['success_rate']:.2f} | {b['tracked_fraction']:.3f} | {b['team_return']:.1f} |"
        for b in base
    ]
    return "\n".join(
        [
            f"Machine: {machine()}; torch {torch.__version__}",
            "",
            f"Training: default config, scenario {scenario} (needs_mode all, learning target, "
            f"{cfg.sparring_worlds} of {cfg.num_envs} worlds sparring against "
            f"{cfg.sparring_policy}, {cfg.target_sparring_worlds} against the "
            f"{cfg.target_sparring_policy} team), {trainer.update} updates, "
            f"{trainer.env_steps:,} env-steps in {wall / 60:.1f} min wall time.",
            f"Evaluation: {episodes} episodes of {cfg.env.max_steps} steps against the scripted "
            "evasive target, evaluation seeds (distinct from training). best.pt: selected every "
            f"{cfg.select_every} updates on {cfg.select_episodes} validation episodes against "
            f"{cfg.select_target} (validation seeds).",
            "",
            "| team | success rate | tracked fraction | team return |",
            "|---|---:|---:|---:|",
            *rows,
            "",
            f"Learning curve: {curve}",
        ]
    )


def plot_curve(rows: list[dict], path: Path) -> Path:
    """Training success rate and team return per update, per world kind (who plays whom)."""
    from matplotlib.figure import Figure

    steps = np.array([r["global_step"] for r in rows]) / 1e6
    fig = Figure(figsize=(9, 3.5))
    ax1, ax2 = fig.subplots(1, 2)
    kinds = {
        "": "learning team vs learning target",
        "_sparring": "learning team vs scripted target",
        "_scripted_team": "scripted team vs learning target",
    }
    for suffix, label in kinds.items():
        if any(f"charts/success_rate{suffix}" in r for r in rows):
            for ax, key in ((ax1, "success_rate"), (ax2, "team_return")):
                values = [r.get(f"charts/{key}{suffix}", np.nan) for r in rows]
                ax.plot(steps, values, label=label, alpha=0.8)
    ax1.set(
        xlabel="env-steps (millions)", ylabel="success rate (training episodes)", ylim=(0, 1.05)
    )
    ax1.legend(fontsize=7)
    ax2.set(xlabel="env-steps (millions)", ylabel="team return (training episodes)")
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path
