"""Independent PPO for every robot, the target included, over the in-process vector env.

Each update: collect ``rollout_steps`` decisions in ``num_envs`` worlds (inference batched
per robot, the team exchanging predictions at each step), then run each robot's own PPO
update on its own data with its own Adam (side by side in threads: ``parallel_updates``).
Updates end on episode boundaries, and checkpoints are written there and only there: an
exception or a second Ctrl-C inside an update leaves the last checkpoint as it was, so a
resumed run always continues from a state that existed, exactly as an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import needsrl
from needsrl.agents.runtime import Decision, NeedsAgents, to_torch
from needsrl.configs import InputError, save_yaml, to_dict
from needsrl.env.vector import VectorTrackingEnv
from needsrl.training.checkpoint import load_network, read_frozen, read_resume, save_checkpoint
from needsrl.training.config import TrainConfig
from needsrl.training.logger import RunLogger
from needsrl.training.pool import OpponentPool
from needsrl.training.ppo import ppo_update, sequence_orders
from needsrl.training.rollout import EpisodeStats, RobotRollout, gae
from needsrl.training.run_lock import RunLock
from needsrl.training.selection import BestSelector
from needsrl.training.sparring import SparringWorlds
from needsrl.world.config import TARGET, TEAM

Obs = dict[str, dict[str, torch.Tensor]]
"""Per agent, each observation key as a tensor ``[N, ...]``."""


class Trainer:
    """A run in ``out_dir``: config.yaml, checkpoint.pt, best.pt, metrics.jsonl, tb/."""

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
        self.lock = RunLock(self.out)  # first: another process may be writing this folder
        with contextlib.ExitStack() as undo:  # undone only if the run cannot be built
            undo.callback(self.lock.release)
            # Everything that can refuse the run is read before the worlds are built.
            saved = read_resume(self.out, cfg) if resume else None
            if (self.out / "record.json").exists():  # a new run would mix its log with it
                raise InputError(f"--out: {self.out} holds a run record; allowed: another folder")
            frozen = read_frozen(cfg) if cfg.target == "frozen" else None
            # More threads than cores only slow down; a larger machine's config still runs.
            self.threads = min(cfg.torch_threads, os.cpu_count() or 1)
            # Inference runs on one thread: the batched networks gain under 5% from a
            # second, and with another process busy on the cores the second thread's
            # barrier waits slowed it 80x (BENCHMARKS.md). Updates use ``self.threads``.
            self._caller_threads = torch.get_num_threads()  # restored by close()
            torch.set_num_threads(1)
            undo.callback(torch.set_num_threads, self._caller_threads)
            torch.manual_seed(cfg.seed)
            scripted = cfg.target if cfg.target not in ("learn", "frozen") else None
            self.env = env or VectorTrackingEnv(
                cfg.env, cfg.num_envs, target_policy=scripted, workers=cfg.env_workers
            )
            undo.callback(self.env.close)
            self._build(saved, frozen)
            undo.pop_all()

    def __enter__(self) -> Trainer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _build(self, saved: dict | None, frozen: dict | None) -> None:
        cfg, n = self.cfg, self.cfg.num_envs
        names = self.env.possible_agents
        spaces = {a: self.env.observation_space(a) for a in names}
        self.agents = NeedsAgents(spaces, cfg.agent_configs(), names, seed=cfg.seed)
        self.trained = [a for a in names if not (a == TARGET and cfg.target == "frozen")]
        if frozen is not None:
            load_network(
                self.agents.networks[TARGET], frozen["networks"][TARGET], cfg.target_checkpoint
            )
        self.optimizers = {
            a: torch.optim.Adam(
                self.agents.networks[a].parameter_groups(*cfg.lrs_of(a)),
                eps=1e-5,
                foreach=True,
            )
            for a in self.trained
        }
        self.worlds = SparringWorlds(cfg, hasattr(self.env, "world_states"))
        self.opponents: OpponentPool | None = None  # fictitious self-play (pool_fraction)
        if cfg.pool_worlds:
            w = self.worlds
            self.opponents = OpponentPool(
                spaces, cfg.agent_configs(), w.past_team, w.past_target, cfg.pool_size, cfg.seed
            )
            self.opponents.add(self.agents)  # the initial networks: the first snapshot
        self.columns = {a: self.worlds.columns(a) for a in names}
        self.generator = torch.Generator().manual_seed(cfg.seed)
        workers = min(self.threads, len(self.trained)) if cfg.parallel_updates else 1
        self.pool = ThreadPoolExecutor(workers, "needsrl-ppo") if workers > 1 else None
        self.selector = BestSelector(self.cfg, self.out / "best.pt")
        self.update, self.env_steps, self.elapsed = 0, 0, 0.0
        self._stop = False
        self.out.mkdir(parents=True, exist_ok=True)
        if saved is not None:
            self._restore(saved)
        else:
            save_yaml(cfg, self.out / "config.yaml")
            self.obs, self.infos = self.env.reset(seed=cfg.seed)
        self.logger = RunLogger(self.out, purge_step=self.env_steps + 1)
        self.logger.truncate(self.update)
        self.states = self.agents.initial_states(n)
        self.starts = torch.ones(n)  # [N]: 1 where the observation starts an episode
        width = {a: self.worlds.count(a) for a in self.trained}
        self.buffers = {
            a: RobotRollout.allocate(
                spaces[a],
                cfg.rollout_steps,
                width[a],
                cfg.seq_len,
                cfg.agent_configs()[a].feature_dim,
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
        """Write checkpoint.pt; called only between updates (see the module docstring)."""
        save_checkpoint(
            self.out / "checkpoint.pt",
            {
                **self._networks_payload(),
                "optimizers": {a: o.state_dict() for a, o in self.optimizers.items()},
                "torch_rng": torch.get_rng_state(),
                "generator": self.generator.get_state(),
                "episode_starts": self.env.episode_starts(),
                "best": {"score": self.selector.best_score},
                "pool": None if self.opponents is None else self.opponents.state_dict(),
            },
        )

    def _restore(self, data: dict[str, Any]) -> None:
        self.agents.load_state_dict(data["networks"])
        for a, o in self.optimizers.items():
            o.load_state_dict(data["optimizers"][a])
        torch.set_rng_state(data["torch_rng"])
        self.generator.set_state(data["generator"])
        counters = data["counters"]
        self.update, self.env_steps = counters["update"], counters["env_steps"]
        self.elapsed = counters["elapsed"]
        self.selector.best_score = data["best"]["score"]
        if self.opponents is not None:
            self.opponents.load_state_dict(data["pool"])
        save_yaml(self.cfg, self.out / "config.yaml")
        self.obs, self.infos = self.env.replay_episode_starts(data["episode_starts"])

    def select(self) -> dict[str, float]:
        """Score the team on the validation worlds; best.pt where it peaks (selection.py)."""
        return self.selector(self.agents, self._networks_payload)

    # --- rollout ------------------------------------------------------------------------
    def _decide(self, obs: Obs) -> dict[str, Decision]:
        with torch.inference_mode():
            return self.agents.act(obs, self.states, self.starts)

    def _env_actions(self, dec: dict[str, Decision], t: int, obs: Obs) -> dict[str, np.ndarray]:
        """Per agent ``[N, 2]``: the networks' actions, the sparring worlds' scripted sides'
        rows replaced by their policies (``SparringWorlds.override``) and the pool worlds'
        frozen sides' rows by theirs (``OpponentPool.act``)."""
        actions = {a: d.action.numpy().copy() for a, d in dec.items()}
        if self.worlds.scripted:  # (an env without world_states has none: the test tasks)
            actions = self.worlds.override(
                actions, self.env.world_states, self.starts.numpy(), self.env_steps + t
            )
        if self.opponents is not None:
            for a, (worlds, frozen) in self.opponents.act(obs, self.starts).items():
                actions[a][worlds] = frozen
        return actions

    def _rewards(
        self,
        rewards: dict[str, np.ndarray],
        dec: dict[str, Decision],
        infos: dict,
        done: np.ndarray,
    ) -> dict[str, torch.Tensor]:
        """Per agent ``[N]``: the step's rewards, plus gamma * V(final observation) where the
        episode was truncated (it is not terminal). V is taken with the LSTM state *after*
        the step, the state that read the observations leading to the final one."""
        rew = {a: torch.as_tensor(r, dtype=torch.float32) for a, r in rewards.items()}
        if not done.any():
            return rew
        final = {a: to_torch(infos["final_observation"][a]) for a in rew}
        after = {a: d.state for a, d in dec.items()}
        with torch.inference_mode():
            values = self.agents.act(final, after, torch.zeros(len(done)), deterministic=True)
        mask = torch.as_tensor(done, dtype=torch.float32)
        return {a: r + self.cfg.gamma * values[a].value * mask for a, r in rew.items()}

    def _store(
        self, t: int, obs: Obs, dec: dict[str, Decision], rew: dict[str, torch.Tensor]
    ) -> None:
        """Write step ``t`` into every trained robot's buffer, its own worlds' columns."""
        for a in self.trained:
            labels = self.infos[a]["train_label_other_shares"]
            self.buffers[a].store(
                t, self.cfg.seq_len, obs[a], dec[a], rew[a], self.starts, self.states[a],
                labels, self.columns[a],
            )  # fmt: skip

    def collect(self) -> dict[str, float]:
        """Fill every trained robot's buffer ``[T, N_robot, ...]``; returns episode
        statistics and timings."""
        names = self.agents.agents
        if self.opponents is not None:
            self.opponents.choose(self.update)  # one snapshot per side for this rollout
        stats = EpisodeStats(names, self.worlds.kinds)
        t_env = t_inf = t_spar = 0.0
        for t in range(self.cfg.rollout_steps):
            t0 = time.perf_counter()
            obs = {a: to_torch(self.obs[a]) for a in names}
            dec = self._decide(obs)
            t1 = time.perf_counter()
            actions = self._env_actions(dec, t, obs)
            t2 = time.perf_counter()
            next_obs, rewards, _, truncations, infos = self.env.step(actions)
            t3 = time.perf_counter()
            done = truncations[names[0]]  # [N] bool; every episode has max_steps steps
            rew = self._rewards(rewards, dec, infos, done)
            self._store(t, obs, dec, rew)
            stats.add(rewards, infos, done)
            self.obs, self.infos = next_obs, infos
            self.states = {a: d.state for a, d in dec.items()}
            self.starts = torch.as_tensor(done, dtype=torch.float32)
            t_inf += t1 - t0 + time.perf_counter() - t3  # the bootstrap is inference too
            t_spar += t2 - t1
            t_env += t3 - t2
        return {
            "perf/env_seconds": t_env,
            "perf/inference_seconds": t_inf,
            "perf/sparring_seconds": t_spar,
            **stats.summary(),
        }

    def learn(self) -> dict[str, float]:
        """GAE and one PPO update per trained robot."""
        cfg = self.cfg
        obs = {a: to_torch(self.obs[a]) for a in self.agents.agents}
        with torch.inference_mode():  # values only: no action is sampled
            last = self.agents.act(obs, self.states, self.starts, deterministic=True)
        orders = {}
        for a in self.trained:
            buf, cols = self.buffers[a], self.columns[a]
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
            net, opt, buf = self.agents.networks[a], self.optimizers[a], self.buffers[a]
            return ppo_update(net, opt, buf, cfg, orders[a], ent_coef=cfg.ent_coef_of(a))

        if self.pool is None:  # one update after another, each on all threads
            torch.set_num_threads(self.threads)
            try:
                results = [update(a) for a in self.trained]
            finally:
                torch.set_num_threads(1)
        else:  # side by side, one thread each: a robot's update touches only its own state
            results = list(self.pool.map(update, self.trained))
        metrics: dict[str, float] = {}
        for a, out in zip(self.trained, results, strict=True):
            metrics.update({k.replace("losses/", f"losses/{a}/"): v for k, v in out.items()})
        return metrics

    # --- the loop -----------------------------------------------------------------------
    def train_update(self) -> dict[str, float]:
        """One update: collect, learn, count, and (every ``select_every``) select."""
        cfg = self.cfg
        t0 = time.perf_counter()
        stats = self.collect()
        t1 = time.perf_counter()
        stats.update(self.learn())
        t2 = time.perf_counter()
        self.update += 1
        if self.opponents is not None and self.update % cfg.pool_every == 0:
            self.opponents.add(self.agents)
        self.env_steps += cfg.env_steps_per_update
        self.elapsed += t2 - t0
        stats["perf/update_seconds"] = t2 - t1
        stats["charts/SPS"] = cfg.env_steps_per_update / (t2 - t0)
        stats["charts/agent_SPS"] = stats["charts/SPS"] * len(self.agents.agents)
        stats["perf/rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        stats["charts/update"] = self.update
        if cfg.select_every and self.update % cfg.select_every == 0 and TEAM[0] in self.trained:
            t3 = time.perf_counter()
            stats.update(self.select())
            stats["perf/select_seconds"] = time.perf_counter() - t3
        return stats

    def run(
        self, progress: bool = True, stop_when: Callable[[], bool] | None = None
    ) -> list[dict[str, float]]:
        """Train until total_env_steps (or max_minutes). A first Ctrl-C stops after the
        current update and saves; a second stops at once, keeping the last checkpoint.
        ``stop_when`` (checked between updates) stops it as a first Ctrl-C does."""
        cfg = self.cfg
        history: list[dict[str, float]] = []
        previous = signal.getsignal(signal.SIGINT)
        updating = False

        def stop(*_: Any) -> None:
            # A second Ctrl-C abandons the update it lands in; one that lands in logging or
            # checkpointing only ends the loop after them: an exception raised inside
            # TensorBoard's writer once left its thread waiting forever.
            if self._stop and updating:
                raise KeyboardInterrupt
            self._stop = True

        signal.signal(signal.SIGINT, stop)
        bar = tqdm(
            total=cfg.total_env_steps, initial=self.env_steps, disable=not progress, unit="step"
        )
        try:
            while self.env_steps < cfg.total_env_steps and not self._stop:
                if stop_when is not None and stop_when():
                    self._stop = True  # as a first Ctrl-C: a second one stops at once
                    break
                if cfg.max_minutes is not None and self.elapsed >= 60 * cfg.max_minutes:
                    break
                updating = True
                stats = self.train_update()
                updating = False
                history.append(stats)
                self.logger.log(self.env_steps, stats)
                if self.update % cfg.checkpoint_every == 0:
                    self.checkpoint()
                bar.update(cfg.env_steps_per_update)
                bar.set_postfix(
                    SPS=f"{stats['charts/SPS']:.0f}",
                    success=f"{stats.get('charts/success_rate', float('nan')):.2f}",
                )
            # Reached only between updates: the state saved here is one that existed.
            if self.update % cfg.checkpoint_every != 0:
                self.checkpoint()
        finally:
            try:  # under this run's handler: a Ctrl-C here cannot raise inside TensorBoard
                bar.close()
                self.logger.close()
            finally:
                signal.signal(signal.SIGINT, previous)
        return history

    def close(self) -> None:
        """Close the worlds, the selector and the update threads, restore the caller's
        thread count and free the run folder: each even if one before it fails."""
        with contextlib.ExitStack() as stack:  # its callbacks run last first: the lock last
            stack.callback(self.lock.release)
            stack.callback(torch.set_num_threads, self._caller_threads)
            if self.pool is not None:
                stack.callback(self.pool.shutdown)
            stack.callback(self.selector.close)
            stack.callback(self.env.close)
