"""``needsrl bench libraries``: training throughput of needsrl's trainer beside RLlib's and
BenchMARL's PPO on the same world, one after another in one run (issue 11).

Each trainer learns every robot (UAV, UGV and the target) on the default world for about
``env_steps`` env-steps after a warm-up (BenchMARL's ``Experiment.run()`` is timed whole, its
first batch included, which counts its start-up against it), in this process, and is timed by the wall clock and
by the process's CPU time (all its threads; the trainers run in-process, so that is the
work they did). The figures are agent-steps (robots x env-steps) per second and per
CPU-second; their ratios to needsrl's are the comparison, measured minutes apart on one
machine.

What each one trains, at the same batch shape where the library allows it (a 3,200 env-step
update, 3 epochs of 4 minibatches, gamma 0.9, lambda 0.95):

- **needsrl**: its own trainer, default config (32 worlds batched, the paper's CNN-LSTM
  networks with the same-step prediction exchange, a quarter of the worlds sparring).
- **RLlib PPO + NeedsRLModule**: the same networks under RLlib's new API stack
  (:mod:`needsrl.interop.rllib_module`), 32 worlds in the driver process (one local env
  runner, so its CPU time is counted; RLlib batches their inference), sequences of 20
  steps.
- **BenchMARL IPPO / MAPPO**: BenchMARL's own models on the task of
  :mod:`needsrl.interop.benchmarl_task`, on its default batched env (one env of all 32
  worlds); IPPO also on TorchRL's ``PettingZooWrapper`` of one world each, batched by
  BenchMARL's ``SerialEnv`` (``envs: serial``), which shows what the wrapper costs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import torch

from needsrl.bench.env_bench import bench_simple_tag, machine
from needsrl.bench.train_bench import _timed_updates
from needsrl.configs import InputError
from needsrl.training.config import TrainConfig

ROBOTS = 3
"""Learning robots in every trainer (the target learns too)."""


@dataclass
class Throughput:
    """One trainer's measured work."""

    name: str
    env_steps: int
    seconds: float
    cpu_seconds: float

    @property
    def per_second(self) -> float:
        return ROBOTS * self.env_steps / self.seconds

    @property
    def per_cpu_second(self) -> float:
        return ROBOTS * self.env_steps / self.cpu_seconds


def _timed(name: str, work: Callable[[], int]) -> Throughput:
    """``work()`` (returns the env-steps it trained), by wall clock and process CPU time."""
    wall, cpu = time.perf_counter(), time.process_time()
    steps = work()
    return Throughput(name, steps, time.perf_counter() - wall, time.process_time() - cpu)


def needsrl_throughput(env_steps: int) -> Throughput:
    """needsrl's trainer, default config; the updates after one warm-up update."""
    cfg = TrainConfig()
    updates = max(1, env_steps // cfg.env_steps_per_update)
    wall, cpu = time.perf_counter(), time.process_time()
    history = _timed_updates(cfg, updates)
    seconds = sum(cfg.env_steps_per_update / h["charts/SPS"] for h in history)
    # The warm-up update and set-up are outside ``seconds``; CPU time is scaled alike.
    cpu_share = seconds / (time.perf_counter() - wall)
    steps = cfg.env_steps_per_update * len(history)
    return Throughput("needsrl trainer", steps, seconds, (time.process_time() - cpu) * cpu_share)


def rllib_throughput(env_steps: int) -> Throughput:
    """RLlib's PPO training the paper's network (NeedsRLModule) on the default world."""
    import ray

    from needsrl.interop.rllib_module import ppo_config

    cfg = TrainConfig()
    config = (
        ppo_config(cfg.env, max_seq_len=cfg.seq_len)
        .env_runners(num_env_runners=0, num_envs_per_env_runner=cfg.num_envs)
        .training(
            train_batch_size_per_learner=cfg.env_steps_per_update,
            minibatch_size=cfg.env_steps_per_update // cfg.minibatches,
            num_epochs=cfg.epochs,
            gamma=cfg.gamma,
            lambda_=cfg.gae_lambda,
            lr=cfg.actor_lr,
        )
        .debugging(seed=0)
    )
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    algo = config.build_algo()
    try:
        algo.train()  # warm-up

        def work() -> int:
            done = 0
            while done < env_steps:
                done = algo.train()["num_env_steps_sampled_lifetime"] - first
            return int(done)

        first = algo.train()["num_env_steps_sampled_lifetime"]
        return _timed("RLlib PPO, NeedsRLModule", work)
    finally:
        algo.stop()
        if started:
            ray.shutdown()


def benchmarl_throughput(algorithm: str, env_steps: int, envs: str = "batched") -> Throughput:
    """BenchMARL's ``algorithm`` (its default MLP on flattened maps) at needsrl's batch
    shape, every robot learning; ``Experiment.run()`` is timed (its first batch included).
    ``envs``: the task's ``envs`` (``batched``: one env of every world; ``serial``: TorchRL's
    ``PettingZooWrapper`` per world in BenchMARL's ``SerialEnv``)."""
    import logging
    import tempfile

    from needsrl.experiments.baselines import benchmarl_batch
    from needsrl.interop.benchmarl_task import make_experiment, read_scalar

    logging.getLogger("torchrl").setLevel(logging.WARNING)  # its INFO lines go to stdout

    with tempfile.TemporaryDirectory(prefix="needsrl-bench-benchmarl-") as folder:
        exp = make_experiment(
            algorithm,
            seed=0,
            env_steps=env_steps,
            folder=folder,
            env={"envs": envs},
            **benchmarl_batch(TrainConfig()),
        )

        def work() -> int:
            exp.run()
            return int(max(read_scalar(exp.folder_name, "counters_total_frames").values()))

        return _timed(f"BenchMARL {algorithm.upper()}, MLP, {envs} envs", work)


def run_libraries_bench(env_steps: int = 12_800) -> str:
    """The markdown report: every trainer's throughput and its ratio to needsrl's."""
    if not isinstance(env_steps, int) or env_steps < TrainConfig().env_steps_per_update:
        allowed = f"an integer >= {TrainConfig().env_steps_per_update} (one update)"
        raise InputError(f"--env-steps: got {env_steps!r}; allowed: {allowed}")
    # RLlib last: Ray's processes may still be winding down after it stops, and would
    # slow whichever trainer came next (in one run IPPO came out slower than MAPPO there).
    rows = [needsrl_throughput(env_steps)]
    rows += [benchmarl_throughput("ippo", env_steps, envs=e) for e in ("serial", "batched")]
    rows += [benchmarl_throughput("mappo", env_steps), rllib_throughput(env_steps)]
    tag = bench_simple_tag(5.0)
    base = rows[0]
    lines = [
        f"Machine: {machine()}; torch {torch.__version__}",
        "",
        f"About {env_steps:,} env-steps per trainer after a warm-up (BenchMARL's run timed "
        f"whole, its start-up included); {ROBOTS} learning robots.",
        "",
        "| trainer | env-steps | agent-steps/s | agent-steps per CPU-second | "
        "vs needsrl (per s) | vs needsrl (per CPU-s) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.name} | {r.env_steps:,} | {r.per_second:,.0f} | {r.per_cpu_second:,.0f} | "
            f"{r.per_second / base.per_second:.2f} | {r.per_cpu_second / base.per_cpu_second:.2f} |"
        )
    lines += ["", f"Machine-speed yardstick: {tag.name}, {tag.per_second:,.0f} env-steps/s."]
    return "\n".join(lines)
