"""The tracking world as a BenchMARL task, so that BenchMARL's algorithms train on it.

``TrackingTask.TRACKING.get_task(config)`` gives the task; :func:`make_experiment` and
:func:`run_experiment` build and run one BenchMARL experiment on it from Python, logging
CSV files that :func:`read_curve` reads back (the ``torchrl`` extra, with BenchMARL).

Design:

- **Config.** The task's config holds ``EnvConfig`` fields by name (``scenario``,
  ``max_steps``, dotted ``uav.max_speed`` or a nested ``uav: {max_speed: ...}``), applied
  with ``needsrl.configs.apply_overrides`` over ``EnvConfig()``: a scenario brings its
  preset, and EnvConfig's own checks name a bad field. Every robot learns by default (the
  paper's setting, the target too); ``target_policy: evasive`` (any name in
  ``needsrl.policies.POLICIES``) lets the env drive the target, so only the team learns.
  Two task-only keys, ``maps`` and ``envs`` (below).
- **Groups.** One group per robot: ``uav``, ``ugv``, ``target`` (TorchRL's default names).
  A group stacks its agents' tensors, and the robots' maps differ (the UAV's is top-down
  over 10 m, 21 x 21 cells; the UGV's and target's a front view over 2 m, 8 x 17), as do
  their vectors (the target has no ``comm``). One group each also means no parameters are
  shared between robots, as in needsrl's own networks.
- **Envs.** ``envs: batched`` (default) gives BenchMARL one env of all its worlds
  (:class:`~needsrl.interop.torchrl_batched.BatchedTrackingEnv`: one needsrl core, the
  wrapper's specs and episodes; 8x less time for a BenchMARL PPO iteration in a profile,
  BENCHMARKS.md); ``envs: serial`` gives it TorchRL's
  ``PettingZooWrapper`` of one world, which BenchMARL batches in a ``SerialEnv``. World
  ``i`` of either gets the same seed and plays the same episodes.
- **Global state.** TorchRL's ``PettingZooWrapper(return_state=True)`` puts the env's
  ``state()`` (``needsrl.env.global_state``) at ``"state"``: MAPPO's and MASAC's critics
  read it; IPPO's read each robot's observation.
- **Observations.** Each robot's observation stays a Composite of its Dict entries.
  ``maps: flat`` (default) flattens ``map`` and ``comm_map`` ``[C, H, W]`` (uint8 one-hot)
  into vectors, so BenchMARL's default MLP (and every algorithm) takes them as they are.
  ``maps: image`` turns the robot's own ``map`` channels-last ``[H, W, C]``, BenchMARL's
  CNN layout, and flattens ``comm_map`` (its shape is the teammate's, so it cannot join
  the image): BenchMARL's CNN then convolves the own map (``model="cnn"`` below).
- **Actions.** 2-D continuous velocities in [-1, 1]: continuous only, so QMIX, VDN and
  IQL (discrete) do not apply.
- **Episodes.** needsrl truncates every robot at ``max_steps`` (never terminates): TorchRL
  reports ``truncated``, so value targets bootstrap at the cut. ``max_steps`` is also the
  evaluation rollout length.
- **Seeding.** Every world the task makes gets its own seed, drawn from (experiment seed,
  ``get_env_fun`` call, world index) with ``numpy.random.SeedSequence``
  (``torchrl_batched.derived_seed``): BenchMARL passes one seed to every env, which would
  give the serial envs of a batch the same worlds. (With ``envs: serial`` and
  ``parallel_collection`` the env function is copied into each worker, which then repeats
  the same seeds.)
- **Counting.** A BenchMARL frame is one step of one world, all its robots at once:
  frames are needsrl's env-steps. :meth:`TrackingClass.log_info` logs ``tracking/*`` at
  the episodes a batch ended: ``team_return`` (UAV's plus UGV's episode return, as
  needsrl's trainer's ``charts/team_return``), ``success_rate``, ``tracked_fraction``.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from benchmarl.algorithms import algorithm_config_registry
from benchmarl.environments.common import Task, TaskClass
from benchmarl.experiment import Callback, Experiment, ExperimentConfig
from benchmarl.models import CnnConfig, MlpConfig
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import Composite
from torchrl.envs import EnvBase, FlattenObservation, PermuteTransform, Transform

from needsrl.configs import InputError, apply_overrides, check, safe_load
from needsrl.env.core import acting_robots
from needsrl.interop.torchrl_batched import BatchedTrackingEnv, derived_seed, single_world_wrapper
from needsrl.world.config import TARGET, UAV, UGV, EnvConfig

GROUPS = {"uav": UAV, "ugv": UGV, "target": TARGET}
"""BenchMARL group name -> the one robot in it."""
TEAM_GROUPS = ("uav", "ugv")
MAPS = ("flat", "image")
"""Values of the task-only key ``maps`` (see the module doc)."""
ENVS = ("batched", "serial")
"""Values of the task-only key ``envs`` (see the module doc)."""
TASK_OPTIONS = {"maps": "flat", "envs": "batched"}
"""Task-config keys that are not EnvConfig fields, with their defaults."""
MODELS = {"mlp": "flat", "cnn": "image"}
"""``make_experiment(model=...)`` -> the ``maps`` layout that model reads."""


def env_config(config: Mapping[str, Any] | None = None) -> EnvConfig:
    """The EnvConfig a task config names: its EnvConfig fields over ``EnvConfig()``."""
    flat: dict[str, Any] = {}
    for key, value in (config or {}).items():
        if key in TASK_OPTIONS:
            continue
        if isinstance(value, Mapping):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    return apply_overrides(EnvConfig(), flat)


class TrackingClass(TaskClass):
    """BenchMARL's task class of the tracking world (see the module doc)."""

    def __init__(self, name: str, config: dict[str, Any] | None) -> None:
        super().__init__(name, dict(config or {}))
        maps = self.config.get("maps", TASK_OPTIONS["maps"])
        check(maps in MAPS, "maps", f"one of {MAPS}", maps)
        envs = self.config.get("envs", TASK_OPTIONS["envs"])
        check(envs in ENVS, "envs", f"one of {ENVS}", envs)
        self.env_config  # noqa: B018 - validates the EnvConfig fields now, by name
        self._calls = 0

    @property
    def env_config(self) -> EnvConfig:
        """The tracking world's config (from ``self.config``, which BenchMARL may replace)."""
        return env_config(self.config)

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        config, call, made = self.env_config, self._calls, itertools.count()
        self._calls += 1
        agents = acting_robots(config, None)
        groups = {g: [a] for g, a in GROUPS.items() if a in agents}
        if self.config.get("envs", TASK_OPTIONS["envs"]) == "batched":
            seeds = [derived_seed(seed, call, i) for i in range(num_envs)]
            return lambda: BatchedTrackingEnv(config, seeds, groups, device)

        def make() -> EnvBase:  # one world; BenchMARL batches num_envs of them
            return single_world_wrapper(
                config, groups, derived_seed(seed, call, next(made)), device
            )

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return self.env_config.max_steps

    def has_render(self, env: EnvBase) -> bool:
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def _group_entries(self, env: EnvBase, keep: str) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()  # a batched env's: one world's
        for group in self.group_map(env):
            for key in list(spec[group].keys()):
                if key != keep:
                    del spec[group][key]
        del spec["state"]
        return spec

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._group_entries(env, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return self._group_entries(env, "info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def get_env_transforms(self, env: EnvBase) -> list[Transform]:
        keys = {
            name: [(g, "observation", name) for g in self.group_map(env)]
            for name in ("map", "comm_map")
        }
        present = set(env.full_observation_spec_unbatched.keys(True, True))
        own, mate = ([k for k in keys[n] if k in present] for n in ("map", "comm_map"))
        if self.config.get("maps", TASK_OPTIONS["maps"]) == "flat":
            return [FlattenObservation(-3, -1, in_keys=own + mate)]
        out: list[Transform] = [PermuteTransform((-2, -1, -3), in_keys=own)]  # CHW -> HWC
        return out + ([FlattenObservation(-3, -1, in_keys=mate)] if mate else [])

    @staticmethod
    def env_name() -> str:
        return "needsrl"

    @staticmethod
    def log_info(batch: TensorDictBase) -> dict[str, float]:
        """``tracking/*`` over the episodes that ended in ``batch`` (none ended: nothing)."""
        done = batch.get(("next", "done"))[..., 0]
        if not bool(done.any()):
            return {}

        def episode_return(group: str) -> float:
            return float(batch.get(("next", group, "episode_reward"))[..., 0, 0][done].mean())

        groups = [g for g in GROUPS if batch.get(("next", g), None) is not None]
        info = batch.get(("next", TEAM_GROUPS[0], "info"))
        out = {
            "tracking/episodes": float(done.sum()),
            "tracking/team_return": sum(episode_return(g) for g in TEAM_GROUPS),
            "tracking/success_rate": float(info.get("success")[..., 0][done].mean()),
            "tracking/tracked_fraction": float(info.get("tracked_fraction")[..., 0][done].mean()),
        }
        if "target" in groups:
            out["tracking/target_return"] = episode_return("target")
        return out


class TrackingTask(Task):
    """BenchMARL's task enum of the tracking world: ``TrackingTask.TRACKING.get_task({...})``."""

    TRACKING = None

    @staticmethod
    def associated_class() -> type[TrackingClass]:
        return TrackingClass

    def get_task(self, config: Mapping[str, Any] | None = None) -> TrackingClass:
        """The task with ``config`` (EnvConfig fields and ``maps``; None: the defaults)."""
        return TrackingClass(self.name, dict(config or {}))

    def get_from_yaml(self, path: str | Path | None = None) -> TrackingClass:
        """The task from a YAML mapping of its config (None: the defaults)."""
        if path is None:
            return self.get_task()
        data = safe_load(Path(path).read_text()) or {}
        if not isinstance(data, dict):
            raise InputError(f"{path}: expected a mapping of task config fields")
        return self.get_task(data)


def _replace(config: Any, overrides: Mapping[str, Any], what: str) -> Any:
    names = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise InputError(f"{unknown[0]}: unknown field of {what}; allowed: {sorted(names)}")
    return dataclasses.replace(config, **overrides)


def _model(name: str) -> Any:
    if name == "mlp":
        return MlpConfig.get_from_yaml()  # BenchMARL's default: 256 x 256, tanh
    # Shaped like needsrl's MapCNN: two 3x3 stride-2 convolutions, then an MLP.
    return CnnConfig(
        cnn_num_cells=[8, 16],
        cnn_kernel_sizes=3,
        cnn_strides=2,
        cnn_paddings=1,
        cnn_activation_class=nn.ReLU,
        mlp_num_cells=[256, 256],
        mlp_layer_class=nn.Linear,
        mlp_activation_class=nn.Tanh,
    )


def make_experiment(
    algorithm: str = "mappo",
    *,
    seed: int = 0,
    env_steps: int = 1_000_000,
    folder: str | Path = "runs/benchmarl",
    env: Mapping[str, Any] | None = None,
    model: str = "mlp",
    frames_per_batch: int | None = None,
    n_envs: int | None = None,
    experiment: Mapping[str, Any] | None = None,
    algorithm_overrides: Mapping[str, Any] | None = None,
    callbacks: Sequence[Callback] = (),
) -> Experiment:
    """A BenchMARL experiment on the tracking world, ready to ``run()``.

    ``algorithm``: a BenchMARL name with continuous actions (ippo, mappo, masac, isac,
    maddpg, iddpg), its YAML defaults updated by ``algorithm_overrides``. ``env_steps``:
    the budget in env-steps (= BenchMARL frames; BenchMARL finishes the last batch).
    ``env``: the task config (EnvConfig fields by name, e.g. ``{"scenario": "occluded",
    "target_policy": "evasive"}``). ``model``: ``mlp`` (flattened maps) or ``cnn`` (a CNN on
    the own map); centralised critics (MAPPO, MASAC, MADDPG) read the state with an MLP.
    ``frames_per_batch`` and ``n_envs`` set BenchMARL's on- and off-policy batch and env
    count (None: its defaults, 6000 and 10); ``experiment`` overrides any other
    ``ExperimentConfig`` field. Logs go to CSV under ``folder`` (created), evaluation off.
    ``callbacks``: BenchMARL callbacks (e.g. to see each batch or loss).
    """
    check(
        algorithm in algorithm_config_registry,
        "algorithm",
        f"one of {sorted(algorithm_config_registry)}",
        algorithm,
    )
    algo_cls = algorithm_config_registry[algorithm]
    check(
        algo_cls.supports_continuous_actions(),
        "algorithm",
        "one with continuous actions (the robots' velocities): ippo, mappo, masac, isac, "
        "maddpg or iddpg",
        algorithm,
    )
    check(model in MODELS, "model", f"one of {sorted(MODELS)}", model)
    check(isinstance(env_steps, int) and env_steps >= 1, "env_steps", "an integer >= 1", env_steps)
    task = TrackingTask.TRACKING.get_task({"maps": MODELS[model], **(env or {})})
    algo = _replace(algo_cls.get_from_yaml(), algorithm_overrides or {}, algo_cls.__name__)
    folder = Path(folder).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    base: dict[str, Any] = {
        "loggers": ["csv"],
        "create_json": False,
        "evaluation": False,
        "render": False,
        "checkpoint_interval": 0,
        "checkpoint_at_end": False,
        "save_folder": str(folder),
        "max_n_frames": env_steps,
        "max_n_iters": None,
    }
    for kind in ("on_policy", "off_policy"):
        if frames_per_batch is not None:
            base[f"{kind}_collected_frames_per_batch"] = frames_per_batch
        if n_envs is not None:
            base[f"{kind}_n_envs_per_worker"] = n_envs
    config = _replace(ExperimentConfig.get_from_yaml(), base, "ExperimentConfig")
    config = _replace(config, experiment or {}, "ExperimentConfig")
    policy_model = _model(model)
    critic_model = _model("mlp") if algo_cls.has_centralized_critic() else _model(model)
    return Experiment(
        task=task,
        algorithm_config=algo,
        model_config=policy_model,
        critic_model_config=critic_model,
        seed=seed,
        config=config,
        callbacks=list(callbacks),
    )


def run_experiment(algorithm: str = "mappo", **kwargs: Any) -> Path:
    """Run :func:`make_experiment` (same arguments) to its budget; return the run's folder
    (``<folder>/<run name>``, whose CSV logs :func:`read_curve` reads)."""
    exp = make_experiment(algorithm, **kwargs)
    exp.run()
    return Path(exp.folder_name)


def scalars_folder(run: str | Path) -> Path:
    """The ``scalars`` folder of BenchMARL's CSV logger under a run's folder."""
    hits = sorted(Path(run).rglob("counters_total_frames.csv"))
    if not hits:
        raise InputError(f"{run}: no BenchMARL CSV logs (scalars/counters_total_frames.csv)")
    return hits[0].parent


def read_scalar(run: str | Path, name: str) -> dict[int, float]:
    """One CSV scalar of a run, ``{iteration: value}``; ``name`` is the file's stem, e.g.
    ``tracking_team_return`` or ``train_uav_loss_objective`` (BenchMARL's key, / -> _)."""
    path = scalars_folder(run) / f"{name}.csv"
    if not path.is_file():
        names = sorted(p.stem for p in path.parent.glob("*.csv"))
        raise InputError(f"{name}: no such scalar in {path.parent}; allowed: {names}")
    with path.open(newline="") as f:
        return {int(row[0]): float(row[1]) for row in csv.reader(f) if row}


def read_curve(
    run: str | Path, metric: str = "tracking_team_return"
) -> tuple[np.ndarray, np.ndarray]:
    """``(env_steps, values)`` of a run: a scalar (default: the team's episode return) at
    each iteration that logged it, against the env-steps collected by then."""
    frames = read_scalar(run, "counters_total_frames")
    values = read_scalar(run, metric)
    its = sorted(set(frames) & set(values))
    return np.array([frames[i] for i in its], np.int64), np.array([values[i] for i in its])
