"""The NumPy batch-1 policy computes exactly what the torch network computes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from needsrl import EnvConfig, make_vector_env
from needsrl.agents.config import AgentConfig
from needsrl.agents.numpy_policy import NumpyPolicy
from needsrl.agents.runtime import NeedsAgents, to_torch


@pytest.mark.parametrize("mode", ["all", "own", "fixed_own", "none"])
def test_numpy_policy_matches_torch_over_an_episode(mode):
    torch.manual_seed(0)
    fixed = (0.2, 0.5, 0.3) if mode.startswith("fixed") else None
    env = make_vector_env(EnvConfig(max_steps=30), 1)
    obs, _ = env.reset(seed=3)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = NeedsAgents(
        spaces, AgentConfig(needs_mode=mode, fixed_shares=fixed), env.possible_agents
    )
    for net in agents.networks.values():  # away from the initialisation's zeros
        for p in net.parameters():
            p.data += 0.1 * torch.randn_like(p)
    policies = {
        a: NumpyPolicy(agents.networks[a], {k: s.shape for k, s in spaces[a].spaces.items()})
        for a in agents.agents
    }
    states = agents.initial_states(1)
    np_states = {a: p.initial_state() for a, p in policies.items()}
    starts = torch.ones(1)
    for _ in range(30):
        with torch.inference_mode():
            dec = agents.act(
                {a: to_torch(o) for a, o in obs.items()}, states, starts, deterministic=True
            )
        preds = {
            a: policies[a](
                {k: v[0] for k, v in obs[a].items()},
                np_states[a],
                None,
            )[2]
            for a in policies
        }
        for a, pol in policies.items():
            mate = {"uav_0": "ugv_0", "ugv_0": "uav_0"}.get(a)
            action, np_states[a], pred = pol(
                {k: v[0] for k, v in obs[a].items()}, np_states[a], preds.get(mate)
            )
            assert np.allclose(action, dec[a].action.numpy()[0], atol=1e-5), a
            assert np.allclose(pred, dec[a].prediction.numpy()[0], atol=1e-5), a
        states = {a: d.state for a, d in dec.items()}
        starts = torch.zeros(1)
        obs, *_ = env.step({a: d.action.numpy() for a, d in dec.items()})
    env.close()


def test_numpy_policy_matches_torch_when_the_team_is_unlinked():
    torch.manual_seed(1)
    env = make_vector_env(EnvConfig(), 1)
    obs, _ = env.reset(seed=4)
    env.close()
    for a in ("uav_0", "ugv_0"):  # out of comm range the env zeroes the teammate's inputs
        obs[a]["comm"][:] = 0.0
        obs[a]["comm_map"][:] = 0
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = NeedsAgents(spaces, AgentConfig(), env.possible_agents)
    for net in agents.networks.values():
        for p in net.parameters():
            p.data += 0.1 * torch.randn_like(p)
    with torch.inference_mode():
        dec = agents.act(
            {a: to_torch(o) for a, o in obs.items()},
            agents.initial_states(1),
            torch.ones(1),
            deterministic=True,
        )
    for a in ("uav_0", "ugv_0"):
        pol = NumpyPolicy(agents.networks[a], {k: s.shape for k, s in spaces[a].spaces.items()})
        action, _, _ = pol({k: v[0] for k, v in obs[a].items()}, pol.initial_state(), None)
        assert np.allclose(action, dec[a].action.numpy()[0], atol=1e-5), a


def test_latency_bench_times_every_network_on_both_paths():
    from needsrl.bench.train_bench import latency
    from needsrl.training.config import TrainConfig

    out = latency(TrainConfig(), repeats=5)
    assert len(out) == 7  # 3 robots x (torch, NumPy) + all three with the exchange
    assert all(ms > 0 for ms in out.values())
