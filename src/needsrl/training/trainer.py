"""Independent PPO for every robot, the target included, over the in-process vector env.

Each update: collect ``rollout_steps`` decisions in ``num_envs`` worlds (inference batched
per robot, the team exchanging predictions at each step), then run each robot's own PPO
update on its own data with its own Adam (side by side in threads: ``parallel_updates``).
Updates end on episode boundaries, which is where checkpoints are written, so a resumed run
continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import resource
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import needsrl
from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.configs import InputError, save_yaml, to_dict
from needsrl.env.vector import VectorTrackingEnv
from needsrl.policies import make_policy, reset_policy
from needsrl.training.checkpoint import load_checkpoint, load_network, save_checkpoint
from needsrl.training.config import TrainConfig
from needsrl.training.logger import RunLogger
from needsrl.training.ppo import ppo_update, sequence_orders
from needsrl.training.rollout import RobotRollout, gae
from needsrl.world.config import TARGET, TEAM

RESUMABLE = ("total_env_steps", "max_minutes", "checkpoint_every")
"""Fields a resumed run may change; any other difference from the saved config is refused."""


def config_differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Dotted names of fields whose values differ between two config dicts."""
    out = []
    for k in sorted(set(a) | set(b)):
        if isinstance(a.get(k), dict) and isinstance(b.get(k), dict):
            out += config_differences(a[k], b[k], f"{prefix}{k}.")
        elif a.get(k) != b.get(k):
            out.append(f"{prefix}{k}")
    return out


class Trainer:
    """A run in ``out_dir``: config.yaml, checkpoint.pt, metrics.jsonl, tb/."""

    def __init__(
        self,
        cfg: TrainConfig,
        out_dir: str | Path,
        resume: bool = False,
        env: VectorTrackingEnv | None = None,
    ) -> None:
        """``env`` replaces the tracking world by any env with VectorTrackingEnv's interface
        (the tests use a memory task); it must hold ``cfg.num_envs`` worlds."""
        self.cfg, self.out = cfg, Path(out_dir)
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        target_policy = cfg.target if cfg.target not in ("learn", "frozen") else None
        self.env = env or VectorTrackingEnv(cfg.env, cfg.num_envs, target_policy=target_policy)
        agents = self.env.possible_agents
        spaces = {a: self.env.observation_space(a) for a in agents}
        self.agents = NeedsAgents(spaces, cfg.agent, agents)
        self.trained = [a for a in agents if not (a == TARGET and cfg.target == "frozen")]
        if cfg.target == "frozen":
            frozen = load_checkpoint(cfg.target_checkpoint)
            load_network(
                self.agents.networks[TARGET], frozen["networks"][TARGET], cfg.target_checkpoint
            )
        self.optimizers = {
            a: torch.optim.Adam(
                self.agents.networks[a].parameter_groups(cfg.actor_lr, cfg.critic_lr),
                eps=1e-5,
                foreach=True,
            )
            for a in self.trained
        }
        # Sparring worlds: a scripted target plays there; the target's PPO never sees them.
        n = cfg.num_envs
        if cfg.sparring_worlds and not hasattr(self.env, "world_state"):
            raise InputError(
                "sparring_fraction: a scripted sparring target needs the tracking world's "
                "state; set it to 0 for this env"
            )
        self.sparring = np.arange(n - cfg.sparring_worlds, n)
        self.sparring_policies = [make_policy(cfg.sparring_policy) for _ in self.sparring]
        self.learned = np.ones(n, bool)  # worlds where the network drives the target
        self.learned[self.sparring] = False
        own = np.flatnonzero(self.learned)
        self.columns = {
            a: own if a == TARGET and len(self.sparring) else slice(None) for a in agents
        }
        self.generator = torch.Generator().manual_seed(cfg.seed)
        workers = min(cfg.torch_threads, len(self.trained)) if cfg.parallel_updates else 1
        self.pool = ThreadPoolExecutor(workers, "needsrl-ppo") if workers > 1 else None
        self.update, self.env_steps, self.elapsed = 0, 0, 0.0
        # The last best_window updates' sparring team returns, and their best mean so far.
        self.recent_sparring: list[float] = []
        self.best_score = float("-inf")
        self._stop = False
        self.out.mkdir(parents=True, exist_ok=True)
        if resume:
            self._resume()
        else:
            save_yaml(cfg, self.out / "config.yaml")
            self.obs, self.infos = self.env.reset(seed=cfg.seed)
        self.logger = RunLogger(self.out)
        self.logger.truncate(self.update)
        self.states = self.agents.initial_states(n)
        self.starts = torch.ones(n)
        dim = cfg.agent.feature_dim
        self.buffers = {
            a: RobotRollout.allocate(
                spaces[a], cfg.rollout_steps, len(own) if a == TARGET else n, cfg.seq_len, dim
            )
            for a in self.trained
        }

    # --- checkpoints --------------------------------------------------------------------
    def _networks_payload(self) -> dict[str, Any]:
        """What every checkpoint holds: version, config, networks and counters."""
        return {
            "version": needsrl.__version__,
            "config": to_dict(self.cfg),
            "networks": self.agents.state_dict(),
            "counters": {
                "update": self.update,
                "env_steps": self.env_steps,
                "elapsed": self.elapsed,
            },
        }

    def checkpoint(self) -> None:
        save_checkpoint(
            self.out / "checkpoint.pt",
            {
                **self._networks_payload(),
                "optimizers": {a: o.state_dict() for a, o in self.optimizers.items()},
                "torch_rng": torch.get_rng_state(),
                "generator": self.generator.get_state(),
                "episode_starts": self.env.episode_starts(),
                "best": {"recent": self.recent_sparring, "score": self.best_score},
            },
        )

    def _keep_best(self, stats: dict[str, float]) -> None:
        """Write best.pt when the windowed team return against the sparring target peaks.

        The sparring worlds play the same scripted evader that evaluation uses, on training
        seeds; with three quarters of its worlds against the co-learning target the team
        can drift away from what beats the evader (BENCHMARKS.md), so the peak is kept.
        """
        size = self.cfg.best_window
        if not size or "charts/team_return_sparring" not in stats:
            return
        recent = (self.recent_sparring + [stats["charts/team_return_sparring"]])[-size:]
        self.recent_sparring = recent
        score = float(np.mean(recent))
        if len(recent) == size and score > self.best_score:
            self.best_score = score
            payload = self._networks_payload()
            payload["counters"]["best_score"] = score
            save_checkpoint(self.out / "best.pt", payload)

    def _resume(self) -> None:
        data = load_checkpoint(self.out / "checkpoint.pt")
        if data.get("version") != needsrl.__version__:
            raise InputError(
                f"{self.out}: checkpoint from needsrl {data.get('version')}, this is "
                f"{needsrl.__version__}; start a new run"
            )
        diff = [
            d for d in config_differences(data["config"], to_dict(self.cfg)) if d not in RESUMABLE
        ]
        if diff:
            raise InputError(
                f"{self.out}: the checkpoint's config differs in {', '.join(diff)}; only "
                f"{', '.join(RESUMABLE)} may change on resume"
            )
        self.agents.load_state_dict(data["networks"])
        for a, o in self.optimizers.items():
            o.load_state_dict(data["optimizers"][a])
        torch.set_rng_state(data["torch_rng"])
        self.generator.set_state(data["generator"])
        counters = data["counters"]
        self.update, self.env_steps = counters["update"], counters["env_steps"]
        self.elapsed = counters["elapsed"]
        best = data.get("best", {"recent": [], "score": float("-inf")})
        self.recent_sparring, self.best_score = best["recent"], best["score"]
        save_yaml(self.cfg, self.out / "config.yaml")
        self.obs, self.infos = self.env.replay_episode_starts(data["episode_starts"])

    # --- rollout ------------------------------------------------------------------------
    def collect(self) -> dict[str, float]:
        """Fill every trained robot's buffer; returns episode statistics and timings."""
        cfg, n = self.cfg, self.cfg.num_envs
        returns = {a: np.zeros(n) for a in self.agents.agents}
        done_returns: dict[str, list[float]] = {a: [] for a in self.agents.agents}
        success, tracked, sparring_success, sparring_team = [], [], [], []
        learned = self.learned
        t_env = t_inf = t_spar = 0.0
        for t in range(cfg.rollout_steps):
            t0 = time.perf_counter()
            obs = {a: to_torch(self.obs[a]) for a in self.agents.agents}
            if t % cfg.seq_len == 0:
                for a in self.trained:
                    h, c = self.states[a]
                    cols = self.columns[a]
                    self.buffers[a].init_states[0][t // cfg.seq_len] = h[cols]
                    self.buffers[a].init_states[1][t // cfg.seq_len] = c[cols]
            with torch.inference_mode():
                dec = self.agents.act(obs, self.states, self.starts)
            actions = {a: d.action.numpy() for a, d in dec.items()}
            t_s = time.perf_counter()
            if len(self.sparring):
                actions[TARGET] = self._sparring_actions(actions[TARGET], t)
            t1 = time.perf_counter()
            next_obs, rewards, _, truncations, infos = self.env.step(actions)
            t2 = time.perf_counter()
            done = truncations[self.agents.agents[0]]
            rew = {a: torch.as_tensor(rewards[a], dtype=torch.float32) for a in self.agents.agents}
            for a in self.agents.agents:
                returns[a] += rewards[a]
            if done.any():
                # Truncation: bootstrap from the value of the final observation (not terminal).
                final = {a: to_torch(infos["final_observation"][a]) for a in self.agents.agents}
                new_states = {a: d.state for a, d in dec.items()}
                with torch.inference_mode():
                    fin = self.agents.act(final, new_states, torch.zeros(n))
                mask = torch.as_tensor(done, dtype=torch.float32)
                if len(self.sparring):
                    team_total = sum(returns[a] for a in TEAM)
                    sparring_team += team_total[done & ~learned].tolist()
                for a in self.agents.agents:
                    rew[a] = rew[a] + cfg.gamma * fin[a].value * mask
                    counted = done & learned if a == TARGET else done
                    done_returns[a] += returns[a][counted].tolist()
                    returns[a][done] = 0.0
                final_info = infos["final_info"][self.agents.agents[0]]
                success += final_info["success"][done & learned].tolist()
                sparring_success += final_info["success"][done & ~learned].tolist()
                tracked += final_info["tracked_fraction"][done & learned].tolist()
            for a in self.trained:
                buf, d, cols = self.buffers[a], dec[a], self.columns[a]
                for k, v in obs[a].items():
                    buf.obs[k][t] = v[cols]
                buf.actions[t], buf.log_probs[t] = d.action[cols], d.log_prob[cols]
                buf.values[t], buf.rewards[t], buf.starts[t] = (
                    d.value[cols],
                    rew[a][cols],
                    self.starts[cols],
                )
                buf.mate_predictions[t] = d.mate_prediction[cols]
                label = self.infos[a]["train_label_other_shares"][cols]
                buf.labels[t] = torch.from_numpy(label).float()
            self.obs, self.infos = next_obs, infos
            self.states = {a: d.state for a, d in dec.items()}
            self.starts = torch.as_tensor(done, dtype=torch.float32)
            t_inf += t_s - t0
            t_spar += t1 - t_s
            t_env += t2 - t1
        stats: dict[str, float] = {
            "perf/env_seconds": t_env,
            "perf/inference_seconds": t_inf,
            "perf/sparring_seconds": t_spar,
        }
        if success:
            stats["charts/success_rate"] = float(np.mean(success))
            stats["charts/tracked_fraction"] = float(np.mean(tracked))
            stats["charts/episodes"] = len(success)
            for a, r in done_returns.items():
                stats[f"charts/return_{a}"] = float(np.mean(r))
            team = [a for a in TEAM if a in done_returns]
            stats["charts/team_return"] = float(sum(np.mean(done_returns[a]) for a in team))
        if sparring_success:
            stats["charts/success_rate_sparring"] = float(np.mean(sparring_success))
            stats["charts/team_return_sparring"] = float(np.mean(sparring_team))
        return stats

    def _sparring_actions(self, target_actions: np.ndarray, t: int) -> np.ndarray:
        """The target's actions with the sparring worlds' rows from their scripted policy."""
        out = target_actions.copy()
        for b, policy in zip(self.sparring, self.sparring_policies, strict=True):
            if self.starts[b]:  # a new episode: seeded by the run's seed, world and step
                rng = np.random.default_rng([self.cfg.seed, int(b), self.env_steps + t])
                reset_policy(policy, rng)
            out[b] = policy(self.env.world_state(int(b)), TARGET)
        return out

    def learn(self) -> dict[str, float]:
        """GAE and one PPO update per trained robot."""
        cfg = self.cfg
        obs = {a: to_torch(self.obs[a]) for a in self.agents.agents}
        with torch.inference_mode():
            last = self.agents.act(obs, self.states, self.starts)
        orders = {}
        for a in self.trained:
            buf = self.buffers[a]
            cols = self.columns[a]
            buf.advantages, buf.returns = gae(
                buf.rewards,
                buf.values,
                buf.starts,
                last[a].value[cols],
                self.starts[cols],
                cfg.gamma,
                cfg.gae_lambda,
            )
            orders[a] = sequence_orders(buf, cfg, self.generator)

        def update(a: str) -> dict[str, float]:
            return ppo_update(
                self.agents.networks[a], self.optimizers[a], self.buffers[a], cfg, orders[a]
            )

        if self.pool is None:
            results = [update(a) for a in self.trained]
        else:
            # Each robot's update touches only its own network and optimiser.
            torch.set_num_threads(1)
            try:
                results = list(self.pool.map(update, self.trained))
            finally:
                torch.set_num_threads(cfg.torch_threads)
        metrics: dict[str, float] = {}
        for a, out in zip(self.trained, results, strict=True):
            metrics.update({k.replace("losses/", f"losses/{a}/"): v for k, v in out.items()})
        return metrics

    # --- the loop -----------------------------------------------------------------------
    def run(self, progress: bool = True) -> list[dict[str, float]]:
        """Train until total_env_steps (or max_minutes); Ctrl-C stops at the next update."""
        cfg = self.cfg
        history: list[dict[str, float]] = []
        previous = signal.getsignal(signal.SIGINT)

        def stop(*_: Any) -> None:
            self._stop = True
            signal.signal(signal.SIGINT, previous)  # a second Ctrl-C interrupts at once

        signal.signal(signal.SIGINT, stop)
        bar = tqdm(
            total=cfg.total_env_steps, initial=self.env_steps, disable=not progress, unit="step"
        )
        try:
            while self.env_steps < cfg.total_env_steps and not self._stop:
                if cfg.max_minutes is not None and self.elapsed >= 60 * cfg.max_minutes:
                    break
                t0 = time.perf_counter()
                stats = self.collect()
                t1 = time.perf_counter()
                stats.update(self.learn())
                t2 = time.perf_counter()
                self.update += 1
                self.env_steps += cfg.env_steps_per_update
                self.elapsed += t2 - t0
                robots = len(self.agents.agents)
                stats["perf/update_seconds"] = t2 - t1
                stats["charts/SPS"] = cfg.env_steps_per_update / (t2 - t0)
                stats["charts/agent_SPS"] = stats["charts/SPS"] * robots
                stats["perf/rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
                stats["charts/update"] = self.update
                history.append(stats)
                self._keep_best(stats)
                self.logger.log(self.env_steps, stats)
                if self.update % cfg.checkpoint_every == 0:
                    self.checkpoint()
                bar.update(cfg.env_steps_per_update)
                bar.set_postfix(
                    SPS=f"{stats['charts/SPS']:.0f}",
                    success=f"{stats.get('charts/success_rate', float('nan')):.2f}",
                )
        finally:
            signal.signal(signal.SIGINT, previous)
            bar.close()
            if self.update % cfg.checkpoint_every != 0 or self._stop:
                self.checkpoint()
            self.logger.close()
        return history

    def close(self) -> None:
        self.env.close()
        if self.pool is not None:
            self.pool.shutdown()
