"""The paper's network under RLlib's PPO (the ray extra, with RLlib; CI installs it)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ray  # no skip: CI installs the ray extra, and a missing one must fail here
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

import needsrl
from needsrl import EnvConfig
from needsrl.agents.config import AgentConfig
from needsrl.agents.runtime import to_torch
from needsrl.configs import InputError
from needsrl.interop.rllib_module import (
    NEEDS_LABELS,
    AddNeedsLabels,
    NeedsRLModule,
    ppo_config,
)
from needsrl.world.config import UAV

TINY = EnvConfig(max_steps=20, n_obstacles=9)


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _tiny(config):
    return (
        config.env_runners(num_env_runners=0, rollout_fragment_length=40)
        .training(train_batch_size_per_learner=120, minibatch_size=60, num_epochs=1)
        .debugging(seed=0)
    )


def test_rllib_ppo_trains_every_robots_network_with_the_needs_loss(local_ray):
    algo = _tiny(ppo_config(TINY)).build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        learners = result["learners"]
        for robot in ("uav_0", "ugv_0", "target_0"):
            for loss in ("policy_loss", "vf_loss", "needs_loss"):
                assert math.isfinite(learners[robot][loss]), (robot, loss)
            assert learners[robot]["needs_loss"] > 0  # L^N saw real labels
        assert result["env_runners"]["num_episodes"] >= 1  # 40-step fragments of 20-step episodes
        module = algo.get_module("uav_0")
        assert isinstance(module, NeedsRLModule) and module.net.team
    finally:
        algo.stop()


def test_rllib_with_a_scripted_target_trains_the_team_alone(local_ray):
    algo = _tiny(ppo_config(TINY, target_policy="evasive")).build_algo()
    try:
        result = algo.train()
        assert set(result["learners"]) - {"__all_modules__"} == {"uav_0", "ugv_0"}
    finally:
        algo.stop()


def test_rllib_module_decides_as_the_network_does_step_by_step():
    """The module's [B, T] pass equals RobotNetwork.encode/decide one step at a time (with
    the teammate's prediction zeroed, as under RLlib)."""
    env = needsrl.make_env(TINY)
    obs, _ = env.reset(seed=3)
    steps = [obs[UAV]]
    for _ in range(4):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
        steps.append(obs[UAV])
    env.close()
    torch.manual_seed(0)
    module = NeedsRLModule(
        observation_space=env.observation_space(UAV),
        action_space=env.action_space(UAV),
        model_config={"agent": {}, "team": True, "max_seq_len": 5},
    )
    seq = {k: torch.from_numpy(np.stack([s[k] for s in steps]))[None] for k in steps[0]}
    state = {k: torch.from_numpy(v)[None] for k, v in module.get_initial_state().items()}
    with torch.no_grad():
        out = module.forward_train({Columns.OBS: seq, Columns.STATE_IN: state})
        net = module.net
        lstm = net.initial_state(1)
        for t, step in enumerate(steps):
            o = {k: v[None] for k, v in to_torch(step).items()}
            features, lstm, prediction = net.encode(o, lstm, torch.zeros(1))
            dist, value, _ = net.decide(
                features, prediction, o["own_needs"][:, 3:6], torch.zeros(1, 3), o["comm"][:, :1]
            )
            np.testing.assert_allclose(
                out[Columns.ACTION_DIST_INPUTS][0, t, :2], dist.mean[0], atol=1e-6
            )
            values = module.compute_values({}, out[Columns.EMBEDDINGS])
            np.testing.assert_allclose(values[0, t], value[0], atol=1e-6)


def test_needs_labels_come_from_the_infos_of_each_step():
    infos = [{"train_label_other_shares": np.array([0.2, 0.3, 0.5]) + k} for k in range(4)]
    episode = SingleAgentEpisode(
        observations=[np.zeros(2)] * 4,
        infos=infos,
        actions=[np.zeros(2)] * 3,
        rewards=[0.0] * 3,
        len_lookback_buffer=0,
    )
    batch: dict = {}
    AddNeedsLabels()(rl_module=None, batch=batch, episodes=[episode])
    (labels,) = batch[NEEDS_LABELS].values()
    np.testing.assert_allclose(
        np.stack(labels), np.stack([i["train_label_other_shares"] for i in infos[:3]])
    )


def test_ppo_config_refuses_bad_settings_by_name():
    with pytest.raises(InputError, match="max_seq_len"):
        ppo_config(TINY, max_seq_len=0)
    with pytest.raises(InputError, match="needs_coef"):
        ppo_config(TINY, needs_coef=float("nan"))
    with pytest.raises(InputError, match="target_agent.action_log_prob"):
        ppo_config(TINY, target_agent=AgentConfig(action_log_prob="clipped"))
    env = needsrl.make_env(TINY)
    with pytest.raises(InputError, match="needs_mode"):
        NeedsRLModule(
            observation_space=env.observation_space(UAV),
            action_space=env.action_space(UAV),
            model_config={"agent": {"needs_mode": "most"}, "team": True},
        )
    with pytest.raises(InputError, match="agent.action_log_prob"):
        NeedsRLModule(
            observation_space=env.observation_space(UAV),
            action_space=env.action_space(UAV),
            model_config={"agent": {"action_log_prob": "clipped"}, "team": True},
        )
    env.close()
