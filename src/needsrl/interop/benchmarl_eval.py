"""A trained BenchMARL experiment playing in needsrl's own episode loop, and its policies
saved for that in another process.

:class:`BenchmarlActor` is an :class:`~needsrl.experiments.episodes.Actor`: it plays some
groups of a BenchMARL experiment on the tracking world (:mod:`needsrl.interop.benchmarl_task`)
in needsrl's :class:`~needsrl.env.vector.VectorTrackingEnv`, so ``play_episodes`` scores
BenchMARL's teams (and targets) on needsrl's evaluation worlds as it scores needsrl's runs.

Design:

- **Observations.** The vector env gives each agent a Dict of batched numpy arrays
  ``[N, ...]``; the actor stacks them as TorchRL's ``PettingZooWrapper`` does (per group,
  ``(group, "observation", key)`` of shape ``[N, 1, ...]``, the group's one agent, in the
  wrapper's dtypes), then applies the task's own env transforms (``get_env_transforms``:
  ``maps: flat`` flattens ``map`` / ``comm_map``; ``maps: image`` permutes the own map), so
  a policy reads exactly what it read in training.
- **Actions.** The group's non-exploring policy (``algorithm.get_policy_for_loss``) under
  ``ExplorationType.DETERMINISTIC``: for PPO's tanh-normal, ``tanh`` of the Gaussian mean;
  no random numbers are drawn, so episodes do not depend on the batch size.
- **Groups.** ``groups`` picks who plays: the team (``uav``, ``ugv``) against a scripted
  target, or ``target`` beside a scripted team (``JointActor``). Each group holds one robot.
- **Saving.** :func:`save_policies` writes one file: each group's policy ``state_dict`` and
  the :func:`~needsrl.interop.benchmarl_task.make_experiment` keyword arguments the run was
  made with (its *settings*), through a temp file, fsync and ``os.replace`` (never
  torn). :func:`load_experiment` reads it with ``torch.load(weights_only=True)`` (no
  pickled code), rebuilds the experiment through ``make_experiment`` with the same settings
  (but one env: the policies do not depend on the env count) and loads the weights. A
  missing file, another format or a policy of other shapes is an :class:`InputError`
  naming the file and what was expected.
"""

from __future__ import annotations

import random
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from benchmarl.experiment import Experiment
from tensordict import TensorDict
from torchrl.envs import Compose
from torchrl.envs.utils import ExplorationType, set_exploration_type

from needsrl.configs import InputError, check
from needsrl.env.vector import VectorTrackingEnv
from needsrl.interop.benchmarl_task import TEAM_GROUPS, make_experiment
from needsrl.training.checkpoint import save_torch_atomic

TARGET_GROUP = "target"
"""The target's group (the team's: ``TEAM_GROUPS``)."""

FORMAT = "needsrl.benchmarl_policies/1"
"""The ``format`` entry of a file :func:`save_policies` writes."""
SETTINGS = (
    "algorithm",
    "seed",
    "env_steps",
    "env",
    "model",
    "frames_per_batch",
    "n_envs",
    "experiment",
    "algorithm_overrides",
)
"""The keyword arguments of ``make_experiment`` a saved file keeps (``algorithm`` required)."""


class BenchmarlActor:
    """Deterministic actions of a BenchMARL experiment's ``groups`` in a vector env."""

    def __init__(self, experiment: Experiment, groups: Sequence[str] = TEAM_GROUPS) -> None:
        groups = list(groups)
        have = sorted(experiment.group_map)
        ok = bool(groups) and len(set(groups)) == len(groups) and set(groups) <= set(have)
        check(ok, "groups", f"distinct groups of this experiment, among {have}", groups)
        for g in groups:
            check(
                len(experiment.group_map[g]) == 1,
                f"groups ({g})",
                "groups of one robot each (the tracking task's)",
                experiment.group_map[g],
            )
        base = experiment.test_env.base_env  # the task's env, before the transforms
        self.groups = groups
        self.agents = {g: experiment.group_map[g][0] for g in groups}
        spec = base.full_observation_spec_unbatched  # a batched env's: one world's
        self.specs = {g: spec[g, "observation"] for g in groups}
        self.policies = {g: experiment.algorithm.get_policy_for_loss(g) for g in groups}
        # Fresh copies of the task's transforms; they skip the groups this actor does not
        # play (e.g. the target's map beside a scripted target).
        self.transform = Compose(*experiment.task.get_env_transforms(base))
        self.transform.set_missing_tolerance(True)

    def reset(self, env: VectorTrackingEnv, seed: int) -> None:
        """Check that ``env`` has this actor's robots and gives them the trained shapes."""
        for g, agent in self.agents.items():
            if agent not in env.possible_agents:
                raise InputError(
                    f"groups: {g} plays {agent}, which this env does not give an action to "
                    f"(its agents: {env.possible_agents}; a scripted target is no agent)"
                )
            space = env.observation_space(agent).spaces
            want = {k: tuple(s.shape[1:]) for k, s in self.specs[g].items()}
            got = {k: tuple(s.shape) for k, s in space.items()}
            if got != want:
                raise InputError(
                    f"env: {agent}'s observation is {got}; the BenchMARL policy of {g} was "
                    f"trained on {want}; allowed: the world it trained in (same shapes)"
                )

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        first = obs[self.agents[self.groups[0]]]
        n = len(next(iter(first.values())))
        groups = {}
        for g, agent in self.agents.items():
            spec = self.specs[g]
            entries = {
                k: torch.as_tensor(np.asarray(obs[agent][k])).to(spec[k].dtype).unsqueeze(1)
                for k in spec.keys()
            }
            observation = TensorDict(entries, batch_size=[n, 1])
            groups[g] = TensorDict({"observation": observation}, batch_size=[n, 1])
        td = self.transform(TensorDict(groups, batch_size=[n]))
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            for g in self.groups:
                td = self.policies[g](td)
        return {agent: td.get((g, "action"))[:, 0].numpy() for g, agent in self.agents.items()}


def _check_settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(settings) - set(SETTINGS))
    check(
        not unknown, "settings", f"keyword arguments of make_experiment among {SETTINGS}", unknown
    )
    check("algorithm" in settings, "settings", "the algorithm among them", sorted(settings))
    return dict(settings)


def save_policies(
    experiment: Experiment,
    path: str | Path,
    settings: Mapping[str, Any],
    meta: Mapping[str, Any] | None = None,
) -> None:
    """Write every group's policy of ``experiment`` to ``path`` (atomically), with the
    ``make_experiment`` keyword arguments it was made with (``settings``: plain values, among
    :data:`SETTINGS`) and ``meta`` (plain values, e.g. the training time) kept beside."""
    settings = _check_settings(settings)
    name = experiment.algorithm_config.associated_class().__name__.lower()
    check(
        settings["algorithm"] == name,
        "settings.algorithm",
        f"the experiment's algorithm ({name})",
        settings["algorithm"],
    )
    data = {
        "format": FORMAT,
        "settings": settings,
        "total_frames": int(experiment.total_frames),
        "meta": dict(meta or {}),
        "groups": {
            g: experiment.algorithm.get_policy_for_loss(g).state_dict()
            for g in experiment.group_map
        },
    }
    save_torch_atomic(path, data)


def read_policies(path: str | Path) -> dict[str, Any]:
    """The contents of a file :func:`save_policies` wrote (``format``, ``settings``,
    ``total_frames``, ``meta``, ``groups``), refused by name unless it is one."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            f"{path}: no saved BenchMARL policies there (expected the file "
            "save_policies writes when a run ends)"
        )
    try:
        data = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as err:  # a torn, foreign or pickled-code file
        raise InputError(
            f"{path}: not a file of saved BenchMARL policies ({type(err).__name__}: "
            f"{str(err).splitlines()[0] if str(err) else ''}); expected save_policies' file"
        ) from None
    expected = {"format", "settings", "total_frames", "meta", "groups"}
    if not isinstance(data, dict) or data.get("format") != FORMAT or set(data) != expected:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InputError(
            f"{path}: format {got!r}; expected a {FORMAT!r} file of save_policies, with "
            f"entries {sorted(expected)}"
        )
    try:
        _check_settings(data["settings"])
    except InputError as err:
        raise InputError(f"{path}: {err}") from None
    return data


@contextmanager
def _keep_random_state() -> Iterator[None]:
    """Python's, NumPy's and torch's global generators as they were, after the block
    (BenchMARL's ``Experiment`` seeds them all when it is built)."""
    states = random.getstate(), np.random.get_state(), torch.random.get_rng_state()
    try:
        yield
    finally:
        random.setstate(states[0])
        np.random.set_state(states[1])
        torch.random.set_rng_state(states[2])


def load_experiment(path: str | Path) -> Experiment:
    """The experiment of a :func:`save_policies` file with its saved policies: rebuilt by
    ``make_experiment`` from the file's settings (with one env; its logs in a temporary
    folder, removed) and closed, so it holds no world; for :class:`BenchmarlActor`."""
    data = read_policies(path)
    settings = {**data["settings"], "n_envs": 1}
    with tempfile.TemporaryDirectory(prefix="needsrl-benchmarl-") as folder:
        with _keep_random_state():
            try:
                experiment = make_experiment(**settings, folder=folder)
            except InputError as err:
                raise InputError(f"{path}: its settings: {err}") from None
        experiment.close()
    saved, groups = data["groups"], sorted(experiment.group_map)
    if not isinstance(saved, dict) or sorted(saved) != groups:
        got = sorted(saved) if isinstance(saved, dict) else saved
        raise InputError(
            f"{path}: holds policies of groups {got}; expected those its settings make: {groups}"
        )
    for g in groups:
        policy = experiment.algorithm.get_policy_for_loss(g)
        _check_state(path, g, saved[g], policy.state_dict())
        policy.load_state_dict(saved[g])
    experiment.total_frames = data["total_frames"]
    return experiment


def _check_state(path: Path | str, group: str, got: Any, want: Mapping[str, Any]) -> None:
    """Refuse a saved state_dict whose entries or shapes differ from the rebuilt policy's."""
    if not isinstance(got, Mapping):
        raise InputError(f"{path}: {group}: expected a policy state_dict, got {type(got)}")
    missing, extra = sorted(set(want) - set(got)), sorted(set(got) - set(want))
    if missing or extra:
        raise InputError(
            f"{path}: {group}'s policy: entries missing {missing}, unexpected {extra}; "
            "expected the policy make_experiment builds from the file's settings"
        )
    for key, value in want.items():
        if isinstance(value, torch.Tensor):
            other = got[key]
            if not isinstance(other, torch.Tensor) or other.shape != value.shape:
                shape = tuple(other.shape) if isinstance(other, torch.Tensor) else type(other)
                raise InputError(
                    f"{path}: {group}'s policy: {key} has shape {shape}; expected "
                    f"{tuple(value.shape)}, the policy its settings build"
                )


__all__ = [
    "FORMAT",
    "SETTINGS",
    "TARGET_GROUP",
    "BenchmarlActor",
    "load_experiment",
    "read_policies",
    "save_policies",
]
