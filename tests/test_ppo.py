"""Recurrent PPO: ratio 1 on replay, GAE, gradient flow, determinism, resume (the memory
task is in test_ppo_memory.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from needsrl import EnvConfig
from needsrl.agents.config import AgentConfig
from needsrl.agents.runtime import NeedsAgents, to_torch
from needsrl.configs import apply_overrides
from needsrl.env.vector import VectorTrackingEnv
from needsrl.training.config import TrainConfig
from needsrl.training.ppo import forward_sequences, to_sequences
from needsrl.training.rollout import gae
from needsrl.training.trainer import Trainer

SMALL_ENV = EnvConfig(max_steps=20, n_obstacles=9)


def small(**overrides) -> TrainConfig:
    """A few-second config: 2 worlds, 40-step rollouts cut into 10-step sequences."""
    base = dict(env=SMALL_ENV, num_envs=2, rollout_steps=40, seq_len=10, minibatches=2, epochs=2)
    base.update(overrides)
    return TrainConfig(**base, total_env_steps=base["num_envs"] * base["rollout_steps"] * 2)


def train_small(folder, **overrides):
    """Train a ``small`` run into ``folder`` (two updates); returns the folder."""
    t = Trainer(small(**overrides), folder)
    t.run(progress=False)
    t.close()
    return folder


@pytest.mark.parametrize("sparring", [0.0, 0.25])
def test_first_minibatch_ratio_is_one(tmp_path, sparring):
    # With a sparring world the target's rollout holds its own three worlds only.
    trainer = Trainer(small(num_envs=4, sparring_fraction=sparring), tmp_path)
    assert len(trainer.worlds.sparring) == (1 if sparring else 0)
    trainer.collect()  # two episodes per world: sequences cross an episode boundary
    for a in trainer.trained:
        buf = trainer.buffers[a]
        buf.advantages, buf.returns = torch.zeros_like(buf.rewards), torch.zeros_like(buf.rewards)
        seqs = to_sequences(buf, trainer.cfg.seq_len)
        assert seqs.starts.sum() > 0, "the test needs an episode start inside the rollout"
        with torch.no_grad():
            log_prob, _, value, *_ = forward_sequences(trainer.agents.networks[a], seqs)
        ratio = (log_prob - seqs.log_probs).exp()
        assert (ratio - 1).abs().max() < 1e-5, (a, (ratio - 1).abs().max())
        # Sequence c * N + n replays world n from step c * L.
        assert torch.allclose(value, _values(buf, trainer.cfg.seq_len), atol=1e-5)
    trainer.close()


def _values(buf, seq_len):
    steps, n = buf.values.shape
    return buf.values.reshape(steps // seq_len, seq_len, n).transpose(0, 1).reshape(seq_len, -1)


def test_lstm_reset_matters_for_the_replay(tmp_path):
    """Replaying without the episode-start resets changes log-probs: the check has teeth."""
    trainer = Trainer(small(), tmp_path)
    torch.manual_seed(0)
    with torch.no_grad():  # away from the initialisation, where actions barely depend on state
        for p in trainer.agents.networks["uav_0"].parameters():
            p += 0.1 * torch.randn_like(p)
    trainer.collect()
    buf = trainer.buffers["uav_0"]
    buf.advantages, buf.returns = torch.zeros_like(buf.rewards), torch.zeros_like(buf.rewards)
    seqs = to_sequences(buf, 10)
    seqs.starts = torch.zeros_like(seqs.starts)
    with torch.no_grad():
        log_prob, *_ = forward_sequences(trainer.agents.networks["uav_0"], seqs)
    assert (log_prob - seqs.log_probs).abs().max() > 1e-3
    trainer.close()


def test_gae_hand_case_with_truncation_bootstrap():
    gamma, lam = 0.9, 0.5
    # One world, 3 steps; the episode is truncated after step 1 (step 2 starts a new one).
    # Truncation: reward of step 1 already holds gamma * V(final obs) = 0.9 * 2.0 = 1.8.
    rewards = torch.tensor([[1.0], [0.5 + 1.8], [1.0]])
    values = torch.tensor([[0.4], [0.3], [0.2]])
    starts = torch.tensor([[1.0], [0.0], [1.0]])
    last_value, last_start = torch.tensor([0.7]), torch.tensor([0.0])
    adv, ret = gae(rewards, values, starts, last_value, last_start, gamma, lam)
    d2 = 1.0 + 0.9 * 0.7 - 0.2  # bootstraps from the value after the rollout
    d1 = 2.3 - 0.3  # next obs starts a new episode: no V(s_2)
    d0 = 1.0 + 0.9 * 0.3 - 0.4
    a2, a1 = d2, d1
    a0 = d0 + gamma * lam * a1
    assert torch.allclose(adv[:, 0], torch.tensor([a0, a1, a2]))
    assert torch.allclose(ret, adv + values)


def _agents(config: AgentConfig | None = None) -> tuple[NeedsAgents, dict]:
    from needsrl import make_vector_env

    env = make_vector_env(SMALL_ENV, 3)
    obs, infos = env.reset(seed=0)
    agents = NeedsAgents(
        {a: env.observation_space(a) for a in env.possible_agents},
        config or AgentConfig(),
        env.possible_agents,
    )
    env.close()
    return agents, {"obs": obs, "infos": infos}


def test_needs_loss_reaches_predictor_and_alignment_only_in_own_network():
    agents, data = _agents()
    obs = {a: to_torch(o) for a, o in data["obs"].items()}
    obs["uav_0"]["comm"][:, 0] = 1.0  # linked: the teammate's prediction is an input
    dec = agents.act(obs, agents.initial_states(3), torch.ones(3))
    label = torch.from_numpy(data["infos"]["uav_0"]["train_label_other_shares"]).float()
    loss = torch.nn.functional.huber_loss(dec["uav_0"].aligned, label, delta=1.5)
    loss.backward()
    uav = agents.networks["uav_0"]
    for part in (uav.predictor, uav.alignment, uav.map_cnn, uav.lstm):
        grads = [p.grad for p in part.parameters()]
        assert any(g is not None and g.abs().sum() > 0 for g in grads), part
    for a in ("ugv_0", "target_0"):
        assert all(p.grad is None for p in agents.networks[a].parameters()), a


def test_policy_loss_stays_in_own_network():
    agents, data = _agents()
    obs = {a: to_torch(o) for a, o in data["obs"].items()}
    dec = agents.act(obs, agents.initial_states(3), torch.ones(3))
    (dec["ugv_0"].log_prob.sum() + dec["ugv_0"].value.sum()).backward()
    assert any(p.grad is not None for p in agents.networks["ugv_0"].actor.parameters())
    for a in ("uav_0", "target_0"):
        assert all(p.grad is None for p in agents.networks[a].parameters()), a


def _metrics(run_dir) -> list[dict]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    # Timings differ between runs; everything learned must not.
    return [
        {
            k: v
            for k, v in r.items()
            if not k.startswith(("perf/", "charts/SPS", "charts/agent_SPS"))
        }
        for r in rows
    ]


@pytest.mark.parametrize(
    "actor_mean, log_prob", [("tanh", "density"), ("linear", "density"), ("tanh", "clipped")]
)
def test_a_mean_pushed_to_the_box_edge_is_logged(tmp_path, actor_mean, log_prob):
    """``losses/ROBOT/mean_at_edge``: ~0 at the initialisation, 1 for a mean driven to a
    corner of the action box (the collapse BENCHMARKS' issue 9 section describes); PPO
    trains with either action log-probability."""
    agent = AgentConfig(actor_mean=actor_mean, action_log_prob=log_prob)
    cfg = small(target_agent=agent)  # two updates
    t = Trainer(cfg, tmp_path)
    with torch.no_grad():
        t.agents.networks["target_0"].actor[-1].bias.copy_(torch.tensor([8.0, -8.0]))
    t.run(progress=False)
    t.close()
    row = json.loads((tmp_path / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["losses/target_0/mean_at_edge"] == 1.0
    assert row["losses/uav_0/mean_at_edge"] < 0.05
    assert np.isfinite(row["losses/target_0/policy_loss"])


def test_same_seed_gives_identical_metrics(tmp_path):
    torch.set_num_threads(1)
    for name in ("a", "b"):
        t = Trainer(small(torch_threads=1), tmp_path / name)
        t.run(progress=False)
        t.close()
    assert _metrics(tmp_path / "a") == _metrics(tmp_path / "b")


def test_parallel_updates_are_deterministic_and_match_sequential_ones(tmp_path):
    # Two torch threads: the three robots' updates run in two threads, one torch thread each.
    # The sequential twin runs on one thread: threads change only its float rounding, and two
    # threads' barrier waits slow a sequential update many times over on busy cores.
    runs, threads = {}, torch.get_num_threads()
    for name, parallel in (("a", True), ("b", True), ("sequential", False)):
        cfg = small(torch_threads=2 if parallel else 1, parallel_updates=parallel)
        t = Trainer(cfg, tmp_path / name)
        assert (t.pool is not None) == parallel
        t.run(progress=False)
        t.close()
        runs[name] = _metrics(tmp_path / name)
    assert torch.get_num_threads() == threads  # the caller's, restored by close()
    assert runs["a"] == runs["b"]
    for par, seq in zip(runs["a"], runs["sequential"], strict=True):
        assert par.keys() == seq.keys()
        for k, v in seq.items():  # the same orders and data: float rounding apart
            assert par[k] == pytest.approx(v, rel=1e-3, abs=1e-5), k


@pytest.mark.parametrize(
    "sparring",
    [
        {},
        {"num_envs": 4, "sparring_fraction": 0.25, "target_sparring_fraction": 0.25},
        {"num_envs": 8, "sparring_fraction": 0.0, "pool_fraction": 0.25, "pool_every": 1},
    ],
    ids=["self-play", "both-sparring-kinds", "opponent-pool"],
)
def test_resumed_run_matches_uninterrupted(tmp_path, sparring):
    # The scripted sides of sparring worlds keep per-episode state (cost fields): updates
    # end on episode boundaries, so a resume restarts them exactly as the run did. The
    # pool's snapshots come back from the checkpoint, and its draws from the seed.
    cfg = small(torch_threads=1, checkpoint_every=1, **sparring)
    full = Trainer(cfg, tmp_path / "full")
    full.run(progress=False)
    full.close()
    half = Trainer(
        apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update}), tmp_path / "half"
    )
    half.run(progress=False)
    half.close()
    resumed = Trainer(cfg, tmp_path / "half", resume=True)
    assert resumed.update == 1
    resumed.run(progress=False)
    resumed.close()
    assert _metrics(tmp_path / "full") == _metrics(tmp_path / "half")


@pytest.mark.parametrize("mode", ["all", "own", "others", "none", "fixed_own", "fixed_others"])
def test_every_needs_mode_trains(tmp_path, mode):
    fixed = (0.2, 0.3, 0.5) if mode.startswith("fixed") else None
    cfg = small(team_agent=AgentConfig(needs_mode=mode, fixed_shares=fixed))
    t = Trainer(cfg, tmp_path)
    history = t.run(progress=False)
    t.close()
    assert len(history) == 2
    for a in ("uav_0", "ugv_0", "target_0"):
        assert np.isfinite(history[-1][f"losses/{a}/policy_loss"])
        needs_loss = history[-1][f"losses/{a}/needs_loss"]
        # The ablation is the team's: the target keeps its full model and its predictor.
        trains = cfg.team_agent.trains_predictor if a != "target_0" else True
        assert (needs_loss > 0) == trains, (a, needs_loss)
        # The prediction's error is logged beside the mean-label baseline's, when it trains.
        for key in ("needs_mae", "needs_mae_mean_label"):
            value = history[-1].get(f"losses/{a}/{key}")
            assert (value is not None) == trains, (a, key)
            assert value is None or 0.0 <= value <= 1.0


def test_aux_predictor_trains_the_predictor_in_own_mode(tmp_path):
    t = Trainer(small(team_agent=AgentConfig(needs_mode="own", aux_predictor=True)), tmp_path)
    history = t.run(progress=False)
    t.close()
    assert history[-1]["losses/uav_0/needs_loss"] > 0


def test_needs_inputs_follow_the_mode():
    own, others = torch.full((1, 3), 0.2), torch.full((1, 3), 0.7)
    expect = {
        "all": (own, others),
        "own": (own, torch.zeros(1, 3)),
        "others": (torch.zeros(1, 3), others),
        "none": (torch.zeros(1, 3), torch.zeros(1, 3)),
        "fixed_own": (torch.tensor([[0.1, 0.8, 0.1]]), others),
        "fixed_others": (own, torch.tensor([[0.1, 0.8, 0.1]])),
    }
    for mode, (e_own, e_others) in expect.items():
        fixed = (0.1, 0.8, 0.1) if mode.startswith("fixed") else None
        agents, _ = _agents(AgentConfig(needs_mode=mode, fixed_shares=fixed))
        x = agents.networks["uav_0"].needs_inputs(own, others)
        assert torch.allclose(x, torch.cat([e_own, e_others], 1)), mode


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"rollout_steps": 30}, "rollout_steps"),
        ({"seq_len": 7}, "seq_len"),
        ({"target": "teleport"}, "target"),
        ({"target": "frozen"}, "target_checkpoint"),
        ({"gamma": 1.5}, "gamma"),
        ({"team_agent.needs_mode": "some"}, "team_agent.needs_mode"),
        ({"team_agent.needs_mode": "fixed_own"}, "team_agent.fixed_shares"),
        ({"target_agent.fixed_shares": [0.5, 0.5, 0.5]}, "target_agent.fixed_shares"),
        ({"agent.needs_mode": "none"}, "agent.needs_mode"),  # renamed: says so
        ({"env.target_policy": "evasive"}, "env.target_policy"),  # target= decides
        ({"target_checkpoint": "runs/x"}, "target_checkpoint"),  # only with target=frozen
        ({"seed": -1}, "seed"),
        ({"num_envs": 100000}, "num_envs"),
        ({"torch_threads": 10000}, "torch_threads"),
        ({"minibatches": 1000}, "minibatches"),
        ({"sparring_fraction": 1.0}, "sparring_fraction"),
        ({"sparring_policy": "teleport"}, "sparring_policy"),
        ({"select_every": -1}, "select_every"),
        ({"select_target": "greedy_pursuit"}, "select_target"),
    ],
)
def test_bad_train_config_names_the_field(overrides, field):
    with pytest.raises(ValueError) as err:
        apply_overrides(TrainConfig(), overrides)
    assert field in str(err.value).split(":")[0], str(err.value)


def test_corrupt_or_foreign_checkpoint_is_refused(tmp_path):
    t = Trainer(small(), tmp_path / "run")
    t.run(progress=False)
    t.close()
    ckpt = tmp_path / "run" / "checkpoint.pt"
    good = ckpt.read_bytes()
    ckpt.write_bytes(good[: len(good) // 2])
    with pytest.raises(ValueError, match="not a readable needsrl checkpoint"):
        Trainer(small(), tmp_path / "run", resume=True)
    ckpt.write_bytes(good)
    with pytest.raises(ValueError, match="differs in .*num_envs"):
        Trainer(small(num_envs=4), tmp_path / "run", resume=True)
    with pytest.raises(ValueError, match="no checkpoint"):
        Trainer(small(), tmp_path / "empty", resume=True)


def test_sparring_worlds_train_the_team_but_not_the_target(tmp_path):
    assert TrainConfig().sparring_worlds == 8  # a quarter of 32
    assert TrainConfig(target="evasive").sparring_worlds == 0
    assert TrainConfig(num_envs=1).sparring_worlds == 0  # the target keeps a world
    trainer = Trainer(
        small(num_envs=4, sparring_fraction=0.5, target_sparring_fraction=0), tmp_path
    )
    stats = trainer.collect()
    assert list(trainer.worlds.sparring) == [2, 3]
    assert trainer.buffers["uav_0"].rewards.shape[1] == 4
    assert trainer.buffers["target_0"].rewards.shape[1] == 2  # its own worlds only
    assert 0.0 <= stats["charts/success_rate_sparring"] <= 1.0
    trainer.learn()  # the target's PPO runs on its two worlds
    trainer.close()


def test_best_checkpoint_holds_the_networks_that_were_scored(tmp_path):
    from needsrl.experiments.episodes import NetworkActor, play_episodes
    from needsrl.experiments.evaluate import evaluate_run, load_agents, load_run
    from needsrl.training.checkpoint import load_checkpoint
    from needsrl.training.selection import SELECT_SEED

    cfg = small(num_envs=4, sparring_fraction=0.5, select_every=1, select_episodes=3)
    cfg = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update * 3})
    trainer = Trainer(cfg, tmp_path)
    history = trainer.run(progress=False)
    trainer.close()
    scores = [h["charts/select_team_return"] for h in history]
    best = load_checkpoint(tmp_path / "best.pt")
    assert best["counters"]["best_score"] == pytest.approx(max(scores))
    assert best["counters"]["update"] == int(np.argmax(scores)) + 1
    # Scored again from best.pt alone, on the validation worlds: the very same score.
    run_cfg, ckpt = load_run(tmp_path, "best")
    agents = load_agents(run_cfg, ckpt, ["uav_0", "ugv_0"], tmp_path)
    env = VectorTrackingEnv(cfg.env, 3, target_policy=cfg.select_target, autoreset=False)
    log = play_episodes(env, 3, NetworkActor(agents), SELECT_SEED)
    env.close()
    assert log.summary()["team_return"] == pytest.approx(max(scores), rel=1e-6)
    result = evaluate_run(tmp_path, episodes=2, target="evasive", checkpoint="best")
    assert result["checkpoint"] == "best"
    assert result["update"] == best["counters"]["update"]
    with pytest.raises(ValueError, match="checkpoint"):
        load_run(tmp_path, checkpoint="latest")
    (tmp_path / "best.pt").rename(tmp_path / "kept.pt")
    with pytest.raises(ValueError, match="select_every"):
        load_run(tmp_path, checkpoint="best")
    (tmp_path / "kept.pt").rename(tmp_path / "best.pt")
    resumed = Trainer(cfg, tmp_path, resume=True)  # the best score survives a resume
    assert resumed.selector.best_score == pytest.approx(max(scores))
    resumed.close()
