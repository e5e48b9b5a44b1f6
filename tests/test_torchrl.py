"""The env under TorchRL's own PettingZoo wrapper, unchanged (the torchrl extra; CI installs it)."""

from __future__ import annotations

import torch
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import needsrl
from needsrl import EnvConfig
from needsrl.env.global_state import state_size


def test_torchrl_rolls_out_across_episode_ends_with_the_global_state():
    env = PettingZooWrapper(env=needsrl.make_env(EnvConfig(max_steps=15)), return_state=True)
    check_env_specs(env)
    torch.manual_seed(0)
    td = env.rollout(50, break_when_any_done=False)  # three episode ends, then a fourth start
    assert td.batch_size == torch.Size([50])
    assert int(td["next", "done"].sum()) == 3
    state = td["next", "state"]
    assert state.shape == (50, state_size(EnvConfig(max_steps=15)))
    assert bool(((state >= -1) & (state <= 1)).all())
    # The infos keep their keys at every step: the episode's success sits at its end.
    success = td["next", "uav", "info", "success"]
    final = td["next", "uav", "info", "final_step"].bool()
    assert final.sum() == 3 and success.shape == final.shape
    env.close()
