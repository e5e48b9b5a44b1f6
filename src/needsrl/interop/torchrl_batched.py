"""N tracking worlds as one TorchRL env of ``batch_size [N]``, for BenchMARL's collectors.

TorchRL's ``PettingZooWrapper`` runs one world per env, and BenchMARL batches such envs in
a ``SerialEnv``: every step then pays the wrapper's per-agent spec look-ups and
tensordict copies once per world, which took about 85% of a BenchMARL PPO iteration on
this env (``cProfile``, 3,200 frames: 57 of 64 s in stepping, 8 s of them in needsrl's
own world). :class:`BatchedTrackingEnv` steps one :class:`~needsrl.env.core.TrackingCore`
holding all N worlds, whose geometry runs as one batch, and fills one tensordict per step.

It is the wrapper's env, only batched: its specs are a ``PettingZooWrapper``'s of one world
(same groups, keys, shapes and dtypes: a single-world probe is built to read them),
expanded to ``[N]``, and world ``i`` given seed ``seeds[i]`` plays exactly the episodes of a
``PettingZooWrapper`` of one world made with that seed (``tests/test_torchrl_batched.py``
compares the two step by step). Partial resets follow TorchRL's ``"_reset"`` mask: only
the worlds that ended start again; the others keep their episode (observing a world
twice gives the same observation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Composite
from torchrl.envs import EnvBase
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

from needsrl.configs import check
from needsrl.env.core import Batch, TrackingCore, check_actions
from needsrl.env.global_state import global_states
from needsrl.env.tracking import TrackingEnv
from needsrl.world.config import EnvConfig


def single_world_wrapper(
    config: EnvConfig,
    group_map: Mapping[str, list[str]],
    seed: int | None = None,
    device: Any = "cpu",
) -> PettingZooWrapper:
    """TorchRL's own wrapper of one tracking world, as the BenchMARL task makes it."""
    return PettingZooWrapper(
        env=TrackingEnv(config),
        return_state=True,
        group_map={g: list(a) for g, a in group_map.items()},
        categorical_actions=True,
        seed=seed,
        device=device,
    )


def derived_seed(seed: int | None, *path: int) -> int | None:
    """A seed of its own for the env or world at ``path`` under ``seed`` (None: None),
    through ``numpy.random.SeedSequence``, so that no two worlds share one."""
    if seed is None:
        return None
    return int(np.random.SeedSequence([seed, *path]).generate_state(1)[0])


class BatchedTrackingEnv(EnvBase):
    """``len(seeds)`` tracking worlds of ``config`` as one TorchRL env (see the module doc).

    ``group_map``: group name -> its agents (each group holds agents of the env: the team
    alone when ``config.target_policy`` drives the target). ``seeds``: world ``i``'s seed
    (None: unseeded), applied as the wrapper applies its one seed (see ``__init__``).
    """

    def __init__(
        self,
        config: EnvConfig,
        seeds: Sequence[int | None],
        group_map: Mapping[str, list[str]],
        device: Any = "cpu",
    ) -> None:
        check(len(seeds) >= 1, "seeds", "one seed (or None) per world, at least one", seeds)
        super().__init__(device=device, batch_size=torch.Size([len(seeds)]))
        self.config = config
        self.core = TrackingCore(config, len(seeds))
        self.group_map = {g: list(a) for g, a in group_map.items()}
        agents = [a for members in self.group_map.values() for a in members]
        check(
            sorted(agents) == sorted(self.core.agents),
            "group_map",
            f"groups that hold every agent of this env once ({self.core.agents})",
            self.group_map,
        )
        probe = single_world_wrapper(config, self.group_map, device=device)
        try:
            self.full_observation_spec_unbatched = probe.full_observation_spec.clone()
            self.full_action_spec_unbatched = probe.full_action_spec.clone()
            self.full_reward_spec_unbatched = probe.full_reward_spec.clone()
            self.full_done_spec_unbatched = probe.full_done_spec.clone()
        finally:
            probe.close()
        # Which groups carry infos is fixed by the specs; asked once, not every step.
        spec_keys = set(self.full_observation_spec_unbatched.keys(True))
        self._info_groups = {g for g in self.group_map if (g, "info") in spec_keys}
        # As the wrapper does when made: each world starts an episode from its seed (which
        # sized the wrapper's specs), and the first reset goes on from there.
        for b, seed in enumerate(seeds):
            self.core.reset(b, seed)

    # --- TorchRL's EnvBase ----------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        """Start every world's episode from a seed, as the wrapper's ``set_seed`` does
        (world ``i``: ``seed + i``, as ``VectorTrackingEnv.reset``); the next reset goes on
        from there."""
        for b in range(self.core.num_envs):
            self.core.reset(b, None if seed is None else seed + b)

    def _reset(
        self, tensordict: TensorDictBase | None = None, seed: int | None = None, **kwargs: Any
    ) -> TensorDictBase:
        """Reset the worlds TorchRL's ``_reset`` mask names (none: all). ``seed`` (as the
        wrapper's ``reset(seed=...)``) reseeds them: world ``i`` gets ``seed + i``."""
        worlds = np.arange(self.core.num_envs)
        mask = self._reset_mask(tensordict)
        if mask is not None:
            worlds = np.flatnonzero(mask.reshape(self.core.num_envs, -1).any(-1).cpu().numpy())
        for b in worlds:
            self.core.reset(int(b), None if seed is None else seed + int(b))
        return self._output(self.core.observe(), step=False)

    def _reset_mask(self, tensordict: TensorDictBase | None) -> torch.Tensor | None:
        """TorchRL's partial-reset signal (the root's ``_reset``, else a group's); None:
        reset every world."""
        if tensordict is None:
            return None
        keys = set(tensordict.keys(True))
        for key in ["_reset", *((g, "_reset") for g in self.group_map)]:
            if key in keys:
                return tensordict.get(key)
        return None

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = {
            agent: tensordict.get((g, "action"))[:, i].detach().cpu().numpy()
            for g, members in self.group_map.items()
            for i, agent in enumerate(members)
        }
        batch = self.core.step(check_actions(actions, self.core.agents, self.core.num_envs))
        return self._output(batch, step=True)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.core.close()
        super().close(raise_if_closed=raise_if_closed)

    # --- one tensordict of every world ----------------------------------------------------
    def _output(self, batch: Batch, step: bool) -> TensorDictBase:
        """The wrapper's tensordict layout, filled for all worlds at once: per group, each
        agent's observation and info entries (in the specs' dtypes), and on a step its
        reward and done flags; at the root, the global state and the done flags."""
        n = self.core.num_envs
        obs_spec = self.full_observation_spec
        done = torch.as_tensor(batch.done if step else np.zeros(n, bool))
        out: dict[str, Any] = {}
        for g, members in self.group_map.items():
            group: dict[str, Any] = {
                "observation": self._stack(obs_spec[g, "observation"], batch.obs, members)
            }
            if g in self._info_groups:
                group["info"] = self._stack(obs_spec[g, "info"], batch.infos, members)
            if step:
                group["reward"] = torch.stack(
                    [torch.as_tensor(batch.rewards[a], dtype=torch.float32) for a in members], 1
                ).unsqueeze(-1)
                flags = done[:, None, None].expand(n, len(members), 1).clone()
                group.update(
                    done=flags, truncated=flags.clone(), terminated=torch.zeros_like(flags)
                )
            out[g] = TensorDict(group, batch_size=[n, len(members)], device=self.device)
        out["state"] = torch.as_tensor(global_states(self.core))
        if step:
            out.update(
                done=done[:, None].clone(),
                truncated=done[:, None].clone(),
                terminated=torch.zeros(n, 1, dtype=torch.bool),
            )
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    @staticmethod
    def _stack(
        spec: Composite, values: Mapping[str, Mapping[str, np.ndarray]], members: list[str]
    ) -> dict[str, torch.Tensor]:
        """``{key: [N, len(members), ...]}`` of each agent's ``[N, ...]`` arrays, cast as the
        spec's leaves are (the wrapper's info entries are float32 whatever their type)."""
        return {
            key: torch.stack([torch.as_tensor(np.asarray(values[a][key])) for a in members], 1)
            .to(leaf.dtype)
            .reshape(leaf.shape)
            for key, leaf in spec.items()
        }
