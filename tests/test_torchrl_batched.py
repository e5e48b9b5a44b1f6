"""BatchedTrackingEnv: one TorchRL env of N worlds that plays exactly the episodes of N
TorchRL PettingZooWrappers in a SerialEnv (BenchMARL's batching of the wrapper)."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402
from torchrl.envs import SerialEnv  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from needsrl.configs import InputError  # noqa: E402
from needsrl.interop.torchrl_batched import (  # noqa: E402
    BatchedTrackingEnv,
    single_world_wrapper,
)
from needsrl.world.config import EnvConfig  # noqa: E402

ALL = {"uav": ["uav_0"], "ugv": ["ugv_0"], "target": ["target_0"]}
TEAM = {"uav": ["uav_0"], "ugv": ["ugv_0"]}


def _random_actions(env, gen: torch.Generator):
    td = env.full_action_spec.zero()
    for key in env.full_action_spec.keys(True, True):
        td.set(key, torch.rand(td.get(key).shape, generator=gen) * 2 - 1)
    return td


def _play(env, steps: int) -> list:
    """``steps`` steps of seeded random actions through TorchRL's own loop (partial resets
    by ``step_and_maybe_reset``), every step's tensordict kept."""
    gen = torch.Generator().manual_seed(5)
    td = env.reset()
    out = []
    for _ in range(steps):
        td.update(_random_actions(env, gen))
        step, td = env.step_and_maybe_reset(td)
        out.append(step.clone())
    return out


@pytest.mark.parametrize(
    ("overrides", "groups"),
    [({}, ALL), ({"target_policy": "evasive", "scenario": "occluded"}, TEAM)],
    ids=["learning-target", "scripted-target-occluded"],
)
def test_batched_env_plays_the_wrappers_episodes(overrides, groups):
    # Short episodes, so that 13 steps cross several episode ends and partial resets.
    cfg = EnvConfig(max_steps=4, **overrides)
    seeds = [3, 17, 40]
    batched = BatchedTrackingEnv(cfg, seeds, groups)
    serial = SerialEnv(
        len(seeds), [lambda s=s: single_world_wrapper(cfg, groups, seed=s) for s in seeds]
    )
    try:
        assert batched.full_observation_spec == serial.full_observation_spec
        assert batched.full_done_spec == serial.full_done_spec
        ours, theirs = _play(batched, 13), _play(serial, 13)
        ends = 0
        for a, b in zip(ours, theirs, strict=True):
            assert set(a.keys(True, True)) == set(b.keys(True, True))
            for key in b.keys(True, True):
                torch.testing.assert_close(a.get(key), b.get(key), rtol=0, atol=0, msg=str(key))
            ends += int(a.get(("next", "done")).sum())
        assert ends == 3 * len(seeds)  # every world ended three episodes
        check_env_specs(batched)  # after: its rollout moves the worlds' random streams on
    finally:
        batched.close()
        serial.close(raise_if_closed=False)


def test_partial_reset_restarts_only_the_worlds_that_ended():
    env = BatchedTrackingEnv(EnvConfig(max_steps=50), [1, 2], ALL)
    try:
        td = env.reset()
        td.update(env.full_action_spec.zero())
        td = env.step(td)["next"]
        pos = env.core.pos.copy()
        td.set("_reset", torch.tensor([[True], [False]]))
        env.reset(td)
        assert list(env.core.steps) == [0, 1]
        assert (env.core.pos[1] == pos[1]).all()  # world 1 kept its episode
    finally:
        env.close()


def test_group_map_must_hold_every_agent():
    with pytest.raises(InputError, match="group_map"):
        BatchedTrackingEnv(EnvConfig(), [0], TEAM)  # the learning target has no group
