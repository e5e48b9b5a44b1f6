"""The NumPy batch-1 path computes exactly what the torch network computes, in every mode."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from needsrl import EnvConfig, make_vector_env
from needsrl.agents.config import NEEDS_MODES, AgentConfig
from needsrl.agents.networks import FixedNeeds
from needsrl.agents.numpy_policy import NumpyPolicy, TeamPolicy
from needsrl.agents.runtime import NeedsAgents, to_torch


def _perturbed(agents: NeedsAgents) -> None:
    for net in agents.networks.values():  # away from the initialisation's zeros
        for p in net.parameters():
            p.data += 0.1 * torch.randn_like(p)


def _first_decision(agents: NeedsAgents, obs: dict) -> dict:
    """Torch's mean-action decisions of every robot at an episode's first step."""
    with torch.inference_mode():
        return agents.act(
            {a: to_torch(o) for a, o in obs.items()},
            agents.initial_states(1),
            torch.ones(1),
            deterministic=True,
        )


def _shapes(space) -> dict:
    return {k: s.shape for k, s in space.spaces.items()}


@pytest.mark.parametrize(
    "mode, actor_mean", [(m, "tanh") for m in NEEDS_MODES] + [("all", "linear")]
)
def test_team_policy_matches_torch_over_an_episode(mode, actor_mean):
    """Every needs mode, the same-step exchange, actions, predictions and values."""
    torch.manual_seed(0)
    fixed = (0.2, 0.5, 0.3) if mode.startswith("fixed") else None
    env = make_vector_env(EnvConfig(max_steps=30), 1)
    obs, _ = env.reset(seed=3)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = NeedsAgents(
        spaces,
        AgentConfig(needs_mode=mode, fixed_shares=fixed, actor_mean=actor_mean),
        env.possible_agents,
    )
    _perturbed(agents)
    policies = {a: NumpyPolicy(agents.networks[a], _shapes(spaces[a])) for a in agents.agents}
    team = TeamPolicy(policies)
    states, starts = agents.initial_states(1), torch.ones(1)
    linked = 0
    for _ in range(30):
        with torch.inference_mode():
            dec = agents.act(
                {a: to_torch(o) for a, o in obs.items()}, states, starts, deterministic=True
            )
        one = {a: {k: v[0] for k, v in o.items()} for a, o in obs.items()}
        np_states = dict(team.states)
        actions = team(one)
        for a in agents.agents:
            assert np.allclose(actions[a], dec[a].action.numpy()[0], atol=1e-5), a
            pol = policies[a]
            features, _, pred = pol.encode(one[a], np_states[a])
            assert np.allclose(pred, dec[a].prediction.numpy()[0], atol=1e-5), a
            mate = dec[a].mate_prediction.numpy()[0]
            link = float(one[a]["comm"][0]) if "comm" in one[a] else 0.0
            _, value = pol.decide(features, pred, one[a]["own_needs"][3:6], mate, link, True)
            assert value == pytest.approx(float(dec[a].value[0]), abs=1e-4), a
        linked += int(obs["uav_0"]["comm"][0, 0])
        states = {a: d.state for a, d in dec.items()}
        starts = torch.zeros(1)
        obs, *_ = env.step({a: d.action.numpy() for a, d in dec.items()})
    env.close()
    assert linked > 0  # the exchange was exercised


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
    _perturbed(agents)
    dec = _first_decision(agents, obs)
    team = TeamPolicy({a: NumpyPolicy(agents.networks[a], _shapes(spaces[a])) for a in spaces})
    actions = team({a: {k: v[0] for k, v in o.items()} for a, o in obs.items()})
    for a in spaces:
        assert np.allclose(actions[a], dec[a].action.numpy()[0], atol=1e-5), a


def test_evaluation_time_fixed_needs_match_torch():
    torch.manual_seed(2)
    env = make_vector_env(EnvConfig(), 1)
    obs, _ = env.reset(seed=5)
    env.close()
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    own, others = torch.tensor([0.1, 0.1, 0.8]), torch.tensor([0.5, 0.1, 0.4])
    fixed = FixedNeeds(own=own, others=others)
    agents = NeedsAgents(
        spaces, AgentConfig(), env.possible_agents, fixed=dict.fromkeys(spaces, fixed)
    )
    _perturbed(agents)
    dec = _first_decision(agents, obs)
    team = TeamPolicy(
        {
            a: NumpyPolicy(agents.networks[a], _shapes(spaces[a]), own.numpy(), others.numpy())
            for a in spaces
        }
    )
    actions = team({a: {k: v[0] for k, v in o.items()} for a, o in obs.items()})
    for a in spaces:
        assert np.allclose(actions[a], dec[a].action.numpy()[0], atol=1e-5), a


def test_latency_bench_times_every_network_on_both_paths():
    from needsrl.bench.train_bench import latency
    from needsrl.training.config import TrainConfig

    out = latency(TrainConfig(), repeats=5)
    # per robot: torch act, NumPy encode + decide; the team step with the exchange on the
    # torch, NumPy and ONNX paths (the onnx extra is installed wherever the tests run)
    assert len(out) == 9
    assert "all three, onnxruntime OnnxTeam, with the exchange" in out
    assert all(ms > 0 for ms in out.values())
