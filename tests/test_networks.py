"""The encoder's features respond to the observation from the first update on."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from needsrl import EnvConfig, make_vector_env
from needsrl.agents.config import AgentConfig
from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.training.checkpoint import load_network


@pytest.fixture(scope="module")
def rollout():
    """Features and observations of every robot over 40 random-action steps in 16 worlds."""
    torch.manual_seed(0)
    env = make_vector_env(EnvConfig(), 16)
    spaces = {a: env.observation_space(a) for a in env.possible_agents}
    agents = NeedsAgents(spaces, AgentConfig(), env.possible_agents)
    obs, _ = env.reset(seed=0)
    states, starts = agents.initial_states(16), torch.ones(16)
    rng = np.random.default_rng(0)
    feats = {a: [] for a in env.possible_agents}
    with torch.inference_mode():
        for _ in range(40):
            dec = agents.act({a: to_torch(o) for a, o in obs.items()}, states, starts)
            for a, d in dec.items():
                feats[a].append(agents.networks[a].features(d.state[0]))
            states, starts = {a: d.state for a, d in dec.items()}, torch.zeros(16)
            obs, *_ = env.step({a: rng.uniform(-1, 1, (16, 2)) for a in env.possible_agents})
    env.close()
    return agents, {a: torch.cat(f) for a, f in feats.items()}


def test_features_vary_across_observations_at_initialisation(rollout):
    # With PyTorch's default initialisation and no normalisation they varied by 0.006 (std
    # across observations; 0.25 now) and the actor's output was the same in every state.
    _, feats = rollout
    for a, f in feats.items():
        assert f.std(0).mean() > 0.1, a


def test_a_network_that_does_not_fit_is_refused_with_the_source_named(rollout):
    agents, _ = rollout
    net = agents.networks["uav_0"]
    state = {k: v for k, v in net.state_dict().items() if not k.startswith("norm.")}
    with pytest.raises(ValueError, match=r"runs/old \(uav_0\): its network does not fit"):
        load_network(net, state, "runs/old (uav_0)")


@pytest.mark.parametrize("actor_mean", ["tanh", "linear"])
def test_a_saturated_tanh_mean_passes_no_gradient_and_a_linear_one_does(actor_mean):
    """Why ``actor_mean: linear`` exists: a mean pushed to a corner of the action box
    (pre-activation 4) can come back only if its gradient survives."""
    from needsrl.agents.networks import RobotNetwork

    env = make_vector_env(EnvConfig(), 1)
    net = RobotNetwork(env.observation_space("target_0"), AgentConfig(actor_mean=actor_mean), False)
    env.close()
    with torch.no_grad():
        net.actor[-1].bias.fill_(4.0)
    mean = net.policy(torch.zeros(1, net.actor[0].in_features)).mean
    mean.sum().backward()
    grad = net.actor[-1].bias.grad
    if actor_mean == "tanh":
        assert torch.allclose(mean, torch.tanh(torch.tensor(4.0)).expand(1, 2))
        assert grad.abs().max() < 2e-3  # 1 - tanh(4)^2
    else:
        assert torch.allclose(mean, torch.full((1, 2), 4.0))  # the env clips the action
        assert torch.allclose(grad, torch.ones(2))


def test_an_unknown_actor_mean_is_refused_by_name():
    from needsrl.configs import InputError

    with pytest.raises(InputError, match="actor_mean"):
        AgentConfig(actor_mean="sigmoid")


@given(
    loc=st.floats(-3.0, 3.0),
    scale=st.floats(0.05, 2.0),
)
@settings(max_examples=30, deadline=None)
def test_the_clipped_log_prob_is_that_of_the_executed_action(loc, scale):
    """``action_log_prob: clipped``: the density inside the box, the Gaussian's tail mass at
    and past a bound; those masses and the density inside add up to 1."""
    from scipy import integrate, stats

    from needsrl.agents.networks import ClippedNormal

    dist = ClippedNormal(torch.tensor([loc]), torch.tensor([scale]))
    inside = torch.tensor([0.3])
    assert torch.allclose(
        dist.log_prob(inside), torch.distributions.Normal(loc, scale).log_prob(inside)
    )
    below = dist.log_prob(torch.tensor([-1.0])).item()
    assert below == pytest.approx(stats.norm.logcdf(-1.0, loc, scale), rel=1e-5, abs=1e-4)
    assert dist.log_prob(torch.tensor([-7.0])).item() == pytest.approx(below)  # same action
    above = dist.log_prob(torch.tensor([2.5])).item()
    assert above == pytest.approx(stats.norm.logsf(1.0, loc, scale), rel=1e-5, abs=1e-4)
    mass, _ = integrate.quad(lambda a: stats.norm.pdf(a, loc, scale), -1.0, 1.0)
    assert np.exp(below) + mass + np.exp(above) == pytest.approx(1.0, abs=1e-4)


def test_a_clipped_sample_stops_pulling_a_mean_past_the_edge():
    """Why it exists: with the density, a sample past the edge pulls the mean toward itself
    however far out the mean already is; scored as the executed action, the pull fades."""
    from needsrl.agents.networks import ClippedNormal

    for kind, far_pull in ((torch.distributions.Normal, 1.0), (ClippedNormal, 1e-3)):
        pulls = []
        for loc in (1.0, 3.0):
            mean = torch.tensor([loc], requires_grad=True)
            kind(mean, torch.tensor([0.4])).log_prob(torch.tensor([loc + 0.5])).sum().backward()
            pulls.append(mean.grad.item())
        assert pulls[0] > 0  # both: a good clipped sample at first pushes the mean out
        assert (pulls[1] > far_pull) == (kind is torch.distributions.Normal)


def test_the_network_scores_actions_as_its_config_says():
    from needsrl.agents.networks import ClippedNormal, RobotNetwork
    from needsrl.configs import InputError

    env = make_vector_env(EnvConfig(), 1)
    space = env.observation_space("target_0")
    env.close()
    for option, kind in (("density", torch.distributions.Normal), ("clipped", ClippedNormal)):
        net = RobotNetwork(space, AgentConfig(action_log_prob=option), False)
        assert type(net.policy(torch.zeros(1, net.actor[0].in_features))) is kind
    with pytest.raises(InputError, match="action_log_prob"):
        AgentConfig(action_log_prob="beta")
