"""N tracking worlds with distinct seeds, batched per agent, for trainers.

In-process by default (one :class:`TrackingCore` holding all worlds, so the geometry runs
as one batch); ``workers=k`` spreads the worlds over ``k`` subprocesses instead, with the
same results bit for bit. What a trainer needs (``step``, ``world_states``, the episode starts
of its checkpoints) works both ways; the views for analysis and rendering are in-process.

``step`` resets a world as soon as its episode is truncated (same-step autoreset): the
returned ``obs`` and ``infos`` of that world are the new episode's first, while
``rewards``/``truncations`` and ``infos["final_observation"]`` / ``infos["final_info"]``
belong to the step that ended the old one (use them to bootstrap a truncated episode).
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import signal
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from needsrl.configs import InputError, from_dict, to_dict
from needsrl.env import spaces as S
from needsrl.env.core import TrackingCore, acting_robots, check_actions, make_sensors
from needsrl.env.global_state import global_states, state_space
from needsrl.policies import Policy
from needsrl.world.config import ROBOTS, TARGET, UAV, UGV, EnvConfig
from needsrl.world.layout import Layout
from needsrl.world.state import WorldState

Nested = dict[str, dict[str, np.ndarray]]

MAX_WORLDS_PER_PROCESS = 1000
"""Worlds one process may hold: each has its own Bullet client, and pybullet 3.2.7 connects
at most 1024 per process (``MAX_PHYSICS_CLIENTS``); 24 stay free for other envs there."""
WORLD_MB = 28
"""Resident memory of one world in MB, nearly all of it its Bullet client (measured)."""


def _available_mb() -> float | None:
    """``MemAvailable`` from /proc/meminfo in MB; None without /proc (not Linux)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def check_num_envs(num_envs: int, workers: int) -> None:
    """Refuse more worlds than Bullet's client table or this machine's memory holds.

    Past either limit the process died without a message (an out-of-memory kill, a
    failed allocation in Bullet) instead of refusing.
    """
    per_process = -(-num_envs // max(workers, 1))
    if per_process > MAX_WORLDS_PER_PROCESS:
        raise InputError(
            f"num_envs: got {num_envs} with workers={workers} ({per_process} worlds in one "
            f"process); allowed: at most {MAX_WORLDS_PER_PROCESS} worlds per process, as each "
            "holds a Bullet client and pybullet connects at most 1024 per process; spread "
            "more over workers=k subprocesses"
        )
    available = _available_mb()
    if available is not None and num_envs * WORLD_MB > available:
        raise InputError(
            f"num_envs: got {num_envs} (about {num_envs * WORLD_MB:,} MB); allowed: at most "
            f"{int(available // WORLD_MB)} on this machine now, as each world's Bullet client "
            f"holds about {WORLD_MB} MB and {available:,.0f} MB are available"
        )


def _shutdown(conns: list[Any], procs: list[Any]) -> None:
    """Stop the workers: close(), or the finaliser of an env dropped without it."""
    for conn in conns:
        try:
            conn.send(("close", None))
        except (BrokenPipeError, OSError):
            pass
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.terminate()
            proc.join(timeout=5)
    for conn in conns:
        conn.close()
    conns.clear()
    procs.clear()


@dataclass
class StepResult:
    """One vector step of some worlds; every array is ``[n, ...]``."""

    obs: Nested
    rewards: dict[str, np.ndarray]
    truncated: np.ndarray
    infos: Nested
    final_obs: Nested
    final_info: Nested


def _step_autoreset(core: TrackingCore, actions: np.ndarray, autoreset: bool = True) -> StepResult:
    if not autoreset and (core.steps >= core.config.max_steps).any():
        raise InputError("step: an episode has ended and autoreset is off; call reset() first")
    batch = core.step(actions)
    final_obs, final_info = batch.obs, batch.infos
    obs, infos = batch.obs, batch.infos
    if autoreset and batch.done.any():
        for b in np.flatnonzero(batch.done):
            core.reset(b)
        fresh = core.observe()  # worlds that did not reset observe exactly as before
        obs, infos = fresh.obs, fresh.infos
    return StepResult(obs, batch.rewards, batch.done.copy(), infos, final_obs, final_info)


def _restart_worlds(core: TrackingCore, cmd: str, items: list[Any]) -> tuple[Nested, Nested]:
    """Start every world of ``core`` anew: ``reset`` from seeds, ``replay`` from
    ``episode_starts`` states; returns the first observations and infos."""
    for b, item in enumerate(items):
        if cmd == "reset":
            core.reset(b, item)
        else:
            core.replay_episode_start(b, item)
    batch = core.observe()
    return batch.obs, batch.infos


def _lean_state(core: TrackingCore, b: int, sent: list[Layout | None]) -> WorldState:
    """World ``b``'s state without the config, and without the layout once the parent has
    it: the parent puts its own objects back (:meth:`VectorTrackingEnv.world_states`).

    Besides the pickling, the identity matters: a scripted policy keeps its cost fields
    while ``state.layout`` *is* the layout it planned on, so a fresh copy every step
    rebuilt them every step (the sparring worlds ran 12x slower)."""
    state = core.world_state(b)
    layout = None if sent[b] is state.layout else state.layout
    sent[b] = state.layout
    return dataclasses.replace(state, config=None, layout=layout)


def _worker(conn: Any, config: dict, num_envs: int, target_policy: Any, autoreset: bool) -> None:
    # The parent decides when the worlds stop: a Ctrl-C to the process group must not end
    # them under a trainer that finishes its rollout and checkpoints them on that signal.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    core = TrackingCore(from_dict(EnvConfig, config), num_envs, target_policy)
    sent: list[Layout | None] = [None] * num_envs  # each world's layout the parent holds
    try:
        while True:
            cmd, data = conn.recv()
            if cmd == "close":
                break
            try:
                if cmd in ("reset", "replay"):
                    conn.send(_restart_worlds(core, cmd, data))
                elif cmd == "step":
                    conn.send(_step_autoreset(core, data, autoreset))
                elif cmd == "world_states":
                    conn.send([_lean_state(core, b, sent) for b in data])
                elif cmd == "episode_starts":
                    conn.send(list(core.episode_starts))
            except InputError as err:  # e.g. a start the config cannot meet: the parent
                conn.send(err)  # raises it, and this worker serves the next command
    except EOFError:  # the parent is gone
        pass
    finally:
        core.close()
        conn.close()


def _concat(parts: list[Nested]) -> Nested:
    return {a: {k: np.concatenate([p[a][k] for p in parts]) for k in parts[0][a]} for a in parts[0]}


class VectorTrackingEnv:
    """``num_envs`` tracking worlds stepped together; per-agent arrays ``[num_envs, ...]``."""

    def __init__(
        self,
        config: EnvConfig | None = None,
        num_envs: int = 8,
        *,
        target_policy: str | Policy | None = None,
        workers: int = 0,
        context: str = "spawn",
        autoreset: bool = True,
    ) -> None:
        """``autoreset=False`` keeps a world at its last step when its episode ends (for
        evaluation and rendering: the final state stays visible); ``reset()`` restarts it."""
        self.config = config = config or EnvConfig()
        if not isinstance(num_envs, int) or num_envs < 1:
            raise InputError(f"num_envs: got {num_envs!r}; allowed: an integer >= 1")
        if not isinstance(workers, int) or not 0 <= workers <= num_envs:
            raise InputError(f"workers: got {workers!r}; allowed: 0 (in-process) to num_envs")
        check_num_envs(num_envs, workers)
        self.num_envs, self.workers, self.autoreset = num_envs, workers, autoreset
        self._core: TrackingCore | None = None
        self._conns: list[Any] = []
        self._procs: list[Any] = []
        # Holds the lists, not self: a dropped env is collected and its workers stopped.
        self._finalizer = weakref.finalize(self, _shutdown, self._conns, self._procs)
        if workers == 0:
            self._core = TrackingCore(config, num_envs, target_policy)
            agents, sensors = self._core.agents, self._core.sensors
        else:
            sizes = [num_envs // workers + (i < num_envs % workers) for i in range(workers)]
            self._sizes = sizes
            self._layouts: list[Layout | None] = [None] * num_envs  # from _lean_state
            ctx = mp.get_context(context)
            for n in sizes:
                parent, child = ctx.Pipe()
                proc = ctx.Process(
                    target=_worker,
                    args=(child, to_dict(config), n, target_policy, autoreset),
                    daemon=True,
                )
                proc.start()
                child.close()
                self._conns.append(parent)
                self._procs.append(proc)
            # Spaces only need the sensors' geometry; the workers hold the worlds.
            sensors, agents = make_sensors(config), acting_robots(config, target_policy)
        self.possible_agents = list(agents)
        self.agents = list(agents)
        mates = {UAV: UGV, UGV: UAV, TARGET: None}
        self._obs_spaces = {
            a: S.observation_space(config, a, sensors, mates[a]) for a in self.possible_agents
        }
        self._act_spaces = {a: S.action_space() for a in self.possible_agents}
        self.state_space = state_space(config)
        """One world's global state space (``state()`` returns ``[num_envs, ...]``)."""

    def _split(self, items: Any) -> list[Any]:
        bounds = np.cumsum([0, *self._sizes])
        return [items[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]

    def observation_space(self, agent: str) -> spaces.Dict:
        """The space of one world's observation of ``agent`` (arrays gain a leading N)."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None) -> tuple[Nested, Nested]:
        """Reset every world; world ``i`` gets ``seed + i`` (fresh entropy with None)."""
        return self._restart(
            "reset", [None if seed is None else seed + i for i in range(self.num_envs)]
        )

    def _restart(self, cmd: str, items: list[Any]) -> tuple[Nested, Nested]:
        if self._core is not None:
            return _restart_worlds(self._core, cmd, items)
        self._send(cmd, self._split(items))
        parts = self._gather()
        return _concat([p[0] for p in parts]), _concat([p[1] for p in parts])

    def world_state(self, index: int) -> WorldState:
        """The privileged state of world ``index``, for scripted policies."""
        return self.world_states([index])[0]

    def world_states(self, indices: list[int]) -> list[WorldState]:
        """The privileged states of the worlds ``indices``: one round trip per worker."""
        indices = [self._index(b) for b in indices]
        if self._core is not None:
            return [self._core.world_state(b) for b in indices]
        bounds = np.cumsum([0, *self._sizes])
        owner = np.searchsorted(bounds, indices, side="right") - 1  # [len(indices)]
        local = np.asarray(indices) - bounds[owner]  # each world's index in its worker
        asked = [local[owner == w].tolist() for w in range(self.workers)]
        self._send("world_states", asked)
        pending = [iter(r) for r in self._gather()]
        states = []
        for b, o in zip(indices, owner, strict=True):  # back in the order asked
            lean = next(pending[o])
            if lean.layout is not None:  # the world's first state of this episode
                self._layouts[b] = lean.layout
            states.append(dataclasses.replace(lean, config=self.config, layout=self._layouts[b]))
        return states

    def state(self) -> np.ndarray:
        """Every world's global state ``[num_envs, state_size]`` (privileged; see
        ``needsrl.env.global_state``), in-process only."""
        if self._core is None:
            raise NotImplementedError("state needs the in-process vector env (workers=0)")
        return global_states(self._core)

    def applied_actions(self) -> np.ndarray:
        """The actions ``[num_envs, 3, 2]`` of the last step as applied (clipped, with a
        scripted target's own), robots in ``ROBOTS`` order (in-process only)."""
        if self._core is None:
            raise NotImplementedError("applied_actions needs the in-process vector env")
        return self._core.last_action.copy()

    def trails(self) -> np.ndarray:
        """Every world's positions ``[num_envs, max_steps + 1, 3, 2]`` (ROBOTS order) from
        its episode's start up to its current step; later rows are stale (in-process only)."""
        if self._core is None:
            raise NotImplementedError("trails needs the in-process vector env (workers=0)")
        return self._core.trails.copy()

    def render_frame(self, index: int = 0) -> np.ndarray:
        """World ``index`` as an RGB frame ``[H, W, 3]`` with its trails (in-process only)."""
        if self._core is None:
            raise NotImplementedError("render_frame needs the in-process vector env (workers=0)")
        from needsrl.render.frame import draw_frame  # Pillow only when rendering

        core = self._core
        steps = min(int(core.steps[index]), self.config.max_steps)
        state = core.world_state(index)
        link = float(np.hypot(*(state.positions[UAV] - state.positions[UGV])))
        return draw_frame(state, core.trails[index, : steps + 1], link < self.config.comm_range)

    def robot_needs(self, index: int = 0) -> dict[str, dict[str, np.ndarray]]:
        """World ``index``'s needs, shares and reward of every robot at the last step,
        agents or not (in-process only; privileged, like ``world_state``)."""
        if self._core is None:
            raise NotImplementedError("robot_needs needs the in-process vector env (workers=0)")
        n = self._core.last_needs
        if n is None:
            raise InputError("robot_needs: no step observed yet; call reset() first")
        return {
            a: {
                "needs": n.needs[index, i],
                "shares": n.shares[index, i],
                "reward": n.rewards[index, i],
            }
            for i, a in enumerate(ROBOTS)
        }

    def episode_starts(self) -> list[dict]:
        """Per world, the random state its current episode started from."""
        if self._core is not None:
            return list(self._core.episode_starts)
        self._send("episode_starts", [None] * self.workers)
        return [start for part in self._gather() for start in part]

    def replay_episode_starts(self, states: list[dict]) -> tuple[Nested, Nested]:
        """Restart every world's current episode from ``episode_starts()``: identical obs."""
        if len(states) != self.num_envs:
            raise InputError(f"states: got {len(states)} worlds; this env has {self.num_envs}")
        return self._restart("replay", states)

    def _index(self, index: int) -> int:
        if not isinstance(index, int | np.integer) or not 0 <= index < self.num_envs:
            raise InputError(f"index: got {index!r}; allowed: a world, 0 to {self.num_envs - 1}")
        return int(index)

    def step(self, actions: dict[str, Any]) -> tuple[Nested, dict, dict, dict, dict]:
        """``actions[agent]`` of shape ``[num_envs, 2]``; returns the 5-tuple, batched."""
        acts = check_actions(actions, self.possible_agents, self.num_envs)
        if self._core is not None:
            r = _step_autoreset(self._core, acts, self.autoreset)
        else:
            self._send("step", self._split(acts))
            parts: list[StepResult] = self._gather()
            r = StepResult(
                _concat([p.obs for p in parts]),
                {a: np.concatenate([p.rewards[a] for p in parts]) for a in self.possible_agents},
                np.concatenate([p.truncated for p in parts]),
                _concat([p.infos for p in parts]),
                _concat([p.final_obs for p in parts]),
                _concat([p.final_info for p in parts]),
            )
        zeros = np.zeros(self.num_envs, bool)
        terminations = {a: zeros.copy() for a in self.possible_agents}
        truncations = {a: r.truncated.copy() for a in self.possible_agents}
        infos: dict[str, Any] = dict(r.infos)
        if r.truncated.any():
            infos["final_observation"] = r.final_obs
            infos["final_info"] = r.final_info
        return r.obs, r.rewards, terminations, truncations, infos

    def _send(self, cmd: str, data: list[Any]) -> None:
        for i, (conn, part) in enumerate(zip(self._conns, data, strict=True)):
            try:
                conn.send((cmd, part))
            except (BrokenPipeError, OSError) as err:
                raise self._dead(i) from err

    def _gather(self) -> list[Any]:
        out = []
        for i, conn in enumerate(self._conns):
            try:
                out.append(conn.recv())
            except (EOFError, OSError) as err:
                raise self._dead(i) from err
        # Every reply is read first, so that the pipes stay in step.
        for item in out:
            if isinstance(item, InputError):
                raise item
        return out

    def _dead(self, i: int) -> RuntimeError:
        self._procs[i].join(timeout=1)
        code = self._procs[i].exitcode
        return RuntimeError(f"vector env worker {i} exited (exit code {code}); see its stderr")

    def close(self) -> None:
        """Free every world (idempotent); a dropped env's finaliser does the same."""
        if self._core is not None:
            self._core.close()
        self._finalizer()

    def __enter__(self) -> VectorTrackingEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["StepResult", "VectorTrackingEnv"]
