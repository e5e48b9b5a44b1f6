"""``needsrl bench env``: env-steps/s of the tracking world, bare Bullet, and MPE simple_tag_v4.

Every figure is measured in this one process, on the real code path, with actions drawn
before the clock starts (so action sampling is not timed). Episodes are the default 100
steps and resets are timed with them, except for the bare-physics figure, which times
``BulletWorld.step`` alone (the world's physics without maps, needs or observations).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import platform
import time
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from needsrl.configs import InputError
from needsrl.env.core import TrackingCore
from needsrl.env.tracking import TrackingEnv
from needsrl.world.config import EnvConfig


@dataclass
class Rate:
    """One measurement: how many env-steps in how many seconds."""

    name: str
    steps: int
    seconds: float

    @property
    def per_second(self) -> float:
        return self.steps / self.seconds


def bench_single_env(config: EnvConfig, seconds: float, seed: int = 0) -> Rate:
    """The PettingZoo env (one world, three learning robots), random actions."""
    env = TrackingEnv(config)
    actions = np.random.default_rng(seed).uniform(-1, 1, (config.max_steps, 3, 2))
    env.reset(seed=seed)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.reset()
        for k in range(config.max_steps):
            env.step({a: actions[k, i] for i, a in enumerate(env.possible_agents)})
        steps += config.max_steps
    elapsed = time.perf_counter() - t0
    env.close()
    return Rate("needsrl TrackingEnv (PettingZoo, 1 world)", steps, elapsed)


def bench_vector_env(config: EnvConfig, num_envs: int, seconds: float, seed: int = 0) -> Rate:
    """The in-process vector env: ``num_envs`` worlds batched in one TrackingCore."""
    from needsrl.env.vector import VectorTrackingEnv

    venv = VectorTrackingEnv(config, num_envs)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (config.max_steps, 3, num_envs, 2))
    venv.reset(seed=seed)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for k in range(config.max_steps):  # the last step autoresets every world
            venv.step({a: actions[k, i] for i, a in enumerate(venv.possible_agents)})
        steps += config.max_steps * num_envs
    elapsed = time.perf_counter() - t0
    venv.close()
    return Rate(f"needsrl VectorTrackingEnv (in-process, {num_envs} worlds)", steps, elapsed)


def bench_bare_physics(config: EnvConfig, seconds: float, seed: int = 0) -> Rate:
    """Bullet stepping alone for the same world: velocity commands in, positions out."""
    core = TrackingCore(config, 1)
    core.reset(0, seed)
    world = core.physics[0]
    velocity = np.random.default_rng(seed).uniform(-1, 1, (config.max_steps, 3, 2))
    velocity *= core.max_speed
    z = core.z[0].copy()
    steps, elapsed = 0, 0.0
    while elapsed < seconds:
        core.reset(0)  # not timed: new layout and spawn
        t0 = time.perf_counter()
        for k in range(config.max_steps):
            z = world.step(velocity[k], z)[:, 2]
        elapsed += time.perf_counter() - t0
        steps += config.max_steps
    core.close()
    return Rate("bare Bullet stepping, same world", steps, elapsed)


SIMPLE_TAG = "simple_tag_v4"
"""The MPE yardstick's module in mpe2 1.2 (the bench extra pins mpe2>=1.2,<2): mpe2 1.2
replaced 1.0's simple_tag_v3 with it, and the benchmark silently lost its yardstick."""


def simple_tag_module() -> ModuleType:
    """``mpe2.simple_tag_v4``; InputError saying to install the bench extra when missing."""
    try:
        return importlib.import_module(f"mpe2.{SIMPLE_TAG}")
    except ImportError as err:
        raise InputError(
            f"mpe2.{SIMPLE_TAG}, the benchmark's MPE yardstick: cannot import it ({err}); "
            "allowed: install the bench extra, pip install -e '.[bench]' (mpe2>=1.2,<2)"
        ) from err


def bench_simple_tag(seconds: float, seed: int = 0) -> Rate:
    """PettingZoo MPE ``simple_tag_v4`` (package ``mpe2``), default settings, 100 cycles."""
    module = simple_tag_module()
    version = importlib.metadata.version("mpe2")
    env = module.parallel_env(max_cycles=100)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    agents = list(env.possible_agents)
    actions = [{a: int(rng.integers(env.action_space(a).n)) for a in agents} for _ in range(100)]
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.reset()
        for k in range(100):
            env.step(actions[k])
        steps += 100
    elapsed = time.perf_counter() - t0
    env.close()
    return Rate(f"MPE {SIMPLE_TAG} (mpe2 {version}, 4 agents)", steps, elapsed)


def bench_planner_and_frames(repeats: int = 20, seed: int = 0) -> list[tuple[str, float]]:
    """Milliseconds per scripted planner build (``CostField``, best of ``repeats``) on the
    default arena, a 60 m arena with 28 obstacles and a winding maze, and per rgb frame."""
    from needsrl.policies.planning import CostField
    from needsrl.world.layout import Layout, random_layout

    def best_ms(call) -> float:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            call()
            times.append(time.perf_counter() - t0)
        return min(times) * 1e3

    rng = np.random.default_rng(seed)
    default = random_layout(EnvConfig(), rng)
    large = random_layout(EnvConfig(arena_size=60.0, n_obstacles=28), rng)
    rows = []  # 8 walls of 18 squares open at alternate ends: the path winds 9 times
    for k, y in enumerate(np.arange(-14.0, 15.0, 4.0)):
        xs = np.arange(-19.0, 16.0, 2.0) if k % 2 == 0 else np.arange(-15.0, 20.0, 2.0)
        rows += [(x, y, 2.0, 5.0) for x in xs]
    maze = Layout(40.0, np.array(rows), 3.0)
    corner = np.array([-18.5, -18.5])
    out = [
        (
            "CostField, 40 m arena, aerial goal near a wall",
            best_ms(lambda: CostField(default, corner, 0.4, aerial=True)),
        ),
        (
            "CostField, 60 m arena, 28 obstacles, ground",
            best_ms(lambda: CostField(large, np.array([-28.0, -28.0]), 0.4, aerial=False)),
        ),
        (
            "CostField, winding maze (9 corridors)",
            best_ms(lambda: CostField(maze, np.array([-19.0, -19.0]), 0.4, aerial=False)),
        ),
    ]
    env = TrackingEnv(EnvConfig(), render_mode="rgb_array")
    env.reset(seed=seed)
    for _ in range(50):
        env.step({a: np.full(2, 0.5, np.float32) for a in env.agents})
    out.append(("rgb_array frame (400 x 400)", best_ms(env.render)))
    env.close()
    return out


def machine() -> str:
    """A one-line description of the machine the figures come from."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if "model name" in line)
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def run(seconds: float = 8.0, num_envs: int = 16, seed: int = 0) -> str:
    """Run every measurement and return a Markdown report."""
    config = EnvConfig()
    simple_tag_module()  # a missing yardstick fails before the other measurements
    rates = [
        bench_single_env(config, seconds, seed),
        bench_vector_env(config, num_envs, seconds, seed),
        bench_bare_physics(config, seconds, seed),
        bench_simple_tag(seconds, seed),
    ]
    single, vector, physics, tag = rates
    lines = [
        f"Machine: {machine()}",
        "",
        "| what | env-steps | seconds | env-steps/s |",
        "|---|---:|---:|---:|",
    ]
    lines += [f"| {r.name} | {r.steps} | {r.seconds:.2f} | {r.per_second:,.0f} |" for r in rates]
    lines.append("")
    lines.append(
        f"- vector env / {SIMPLE_TAG}: {vector.per_second / tag.per_second:.2f}x; "
        f"single env / {SIMPLE_TAG}: {single.per_second / tag.per_second:.2f}x"
    )
    lines.append(
        f"- bare physics / single env: {physics.per_second / single.per_second:.2f}x "
        f"(Bullet is {single.per_second / physics.per_second:.0%} of a single env's step time)"
    )
    goal = 3000
    best = max(single.per_second, vector.per_second)
    lines.append(
        f"- goal >= {goal:,} env-steps/s in one process: {'met' if best >= goal else 'NOT met'}"
    )
    tag_ms = 1e3 / tag.per_second
    lines += [
        "",
        f"| scripted planner and rendering | ms | in {SIMPLE_TAG} steps |",
        "|---|---:|---:|",
    ]
    lines += [
        f"| {name} | {ms:.2f} | {ms / tag_ms:.2f} |" for name, ms in bench_planner_and_frames()
    ]
    return "\n".join(lines)
