"""The training loop never saves a state that did not exist; refusals are clear and hold
no worlds; the target's PPO sees only its own worlds; truncation bootstraps correctly."""

from __future__ import annotations

import json
import os
import shutil
import signal

import numpy as np
import pytest
import torch
from test_ppo import _metrics, small

from needsrl.configs import apply_overrides
from needsrl.training import trainer as trainer_module
from needsrl.training.checkpoint import load_checkpoint
from needsrl.training.rollout import gae
from needsrl.training.trainer import Trainer


def _run(cfg, path, **kw) -> Trainer:
    t = Trainer(cfg, path, **kw)
    t.run(progress=False)
    t.close()
    return t


def test_an_exception_inside_an_update_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    cfg = small(checkpoint_every=1)
    one = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update})
    _run(one, tmp_path)
    before = (tmp_path / "checkpoint.pt").read_bytes()
    real = trainer_module.ppo_update

    def half_then_crash(net, optimizer, *args, **kwargs):
        real(net, optimizer, *args, **kwargs)  # the first robot's update is applied ...
        raise RuntimeError("a bug in the middle of an update")  # ... then it crashes

    monkeypatch.setattr(trainer_module, "ppo_update", half_then_crash)
    t = Trainer(cfg, tmp_path, resume=True)
    with pytest.raises(RuntimeError, match="middle of an update"):
        t.run(progress=False)
    t.close()
    assert (tmp_path / "checkpoint.pt").read_bytes() == before  # untouched
    monkeypatch.setattr(trainer_module, "ppo_update", real)
    _run(cfg, tmp_path, resume=True)  # resumes from update 1 as if nothing happened
    _run(cfg, tmp_path / "clean")
    assert _metrics(tmp_path) == _metrics(tmp_path / "clean")


def test_a_second_ctrl_c_stops_at_once_and_keeps_a_consistent_checkpoint(tmp_path, monkeypatch):
    # One update after another (the calls are counted), on one thread: two threads' barrier
    # waits slow a sequential update many times over when the cores are busy.
    one_by_one = small(checkpoint_every=1, parallel_updates=False, torch_threads=1)
    cfg = apply_overrides(one_by_one, {"total_env_steps": 80 * 3})
    real = trainer_module.ppo_update
    calls = {"n": 0}

    def interrupted(net, optimizer, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:  # inside the second update: Ctrl-C, and again a second later
            os.kill(os.getpid(), signal.SIGINT)
            real(net, optimizer, *args, **kwargs)
            os.kill(os.getpid(), signal.SIGINT)
        return real(net, optimizer, *args, **kwargs)

    monkeypatch.setattr(trainer_module, "ppo_update", interrupted)
    t = Trainer(cfg, tmp_path)
    with pytest.raises(KeyboardInterrupt):
        t.run(progress=False)
    t.close()
    ckpt = load_checkpoint(tmp_path / "checkpoint.pt", kind="resume")
    assert ckpt["counters"]["update"] == 1
    # Adam's step counts are those of one clean update, for every robot.
    steps = {
        a: {int(s["step"]) for s in o["state"].values()} for a, o in ckpt["optimizers"].items()
    }
    assert all(v == {cfg.epochs * cfg.minibatches} for v in steps.values()), steps
    monkeypatch.setattr(trainer_module, "ppo_update", real)
    _run(cfg, tmp_path, resume=True)
    _run(cfg, tmp_path / "clean")
    assert _metrics(tmp_path) == _metrics(tmp_path / "clean")


def test_tensorboard_drops_the_points_of_an_interrupted_session(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    cfg = small(checkpoint_every=2)
    three = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update * 3})
    _run(apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update * 2}), tmp_path)
    # A session that logged update 3 and died before its checkpoint: resume rewrites it.
    ckpt = (tmp_path / "checkpoint.pt").read_bytes()
    _run(three, tmp_path, resume=True)
    (tmp_path / "checkpoint.pt").write_bytes(ckpt)
    _run(three, tmp_path, resume=True)
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    steps = [e.step for e in events.Scalars("charts/SPS")]
    assert steps == sorted(set(steps)) and len(steps) == 3, steps
    assert len((tmp_path / "metrics.jsonl").read_text().splitlines()) == 3


def test_a_refused_resume_builds_no_world(tmp_path, monkeypatch):
    _run(small(), tmp_path)

    def no_world(*args, **kwargs):
        raise AssertionError("a world was built before the refusal")

    monkeypatch.setattr(trainer_module, "VectorTrackingEnv", no_world)
    with pytest.raises(ValueError, match="differs in .*num_envs"):
        Trainer(small(num_envs=4), tmp_path, resume=True)


def test_incomplete_checkpoints_are_refused_by_what_they_lack(tmp_path):
    cfg = small(num_envs=4, sparring_fraction=0.5, select_every=1, select_episodes=2)
    _run(cfg, tmp_path / "run")
    shutil.copy(tmp_path / "run" / "best.pt", tmp_path / "run" / "checkpoint.pt")
    with pytest.raises(ValueError, match="holds no optimizers.*cannot resume"):
        Trainer(cfg, tmp_path / "run", resume=True)
    _run(small(target="evasive"), tmp_path / "scripted")
    with pytest.raises(ValueError, match="target_checkpoint: .* holds no target network"):
        Trainer(
            small(target="frozen", target_checkpoint=str(tmp_path / "scripted")), tmp_path / "f"
        )


def test_the_target_learns_from_its_own_worlds_only(tmp_path, monkeypatch):
    """A config that really has a sparring world (round(0.25 * 4) = 1): the target's
    buffer holds exactly its own worlds' data, and its GAE and ratio use nothing else."""
    cfg = small(num_envs=4, sparring_fraction=0.25)
    t = Trainer(cfg, tmp_path)
    assert list(t.worlds.sparring) == [3]
    own = [0, 1, 2]
    seen = {"rewards": [], "actions": [], "obs": []}
    real_step = t.env.step

    def recording_step(actions):
        seen["actions"].append({a: np.array(v) for a, v in actions.items()})
        out = real_step(actions)
        seen["rewards"].append(out[1]["target_0"].copy())
        return out

    seen["obs"].append(t.obs["target_0"]["vector"].copy())
    monkeypatch.setattr(t.env, "step", recording_step)
    bootstrapped = []
    real_rewards = t._rewards

    def spy(rewards, dec, infos, done):
        out = real_rewards(rewards, dec, infos, done)
        bootstrapped.append(out["target_0"].clone())
        return out

    monkeypatch.setattr(t, "_rewards", spy)
    t.collect()
    buf = t.buffers["target_0"]
    assert buf.rewards.shape == (cfg.rollout_steps, 3)
    done = torch.zeros(cfg.rollout_steps, dtype=torch.bool)
    done[cfg.env.max_steps - 1 :: cfg.env.max_steps] = True
    env_rewards = torch.tensor(np.stack(seen["rewards"])[:, own], dtype=torch.float32)
    assert torch.allclose(buf.rewards[~done], env_rewards[~done])
    # At the truncations: its own worlds' rewards with gamma * V(final observation).
    boot = torch.stack(bootstrapped)[:, own]
    assert torch.allclose(buf.rewards[done], boot[done])
    assert not torch.allclose(buf.rewards[done], env_rewards[done])
    env_actions = torch.tensor(np.stack([s["target_0"] for s in seen["actions"]])[:, own])
    assert torch.allclose(buf.actions, env_actions.float())  # the network's, not the script's
    assert torch.equal(buf.obs["vector"][0], torch.from_numpy(seen["obs"][0][own]))
    captured = {}
    real_update = trainer_module.ppo_update

    def capture(net, optimizer, data, cfg_, orders, **kwargs):
        out = real_update(net, optimizer, data, cfg_, orders, **kwargs)
        if net is t.agents.networks["target_0"]:
            captured["data"] = data
            captured["metrics"] = out
        return out

    monkeypatch.setattr(trainer_module, "ppo_update", capture)
    with torch.inference_mode():
        last = t.agents.act(
            {a: {k: torch.from_numpy(v) for k, v in o.items()} for a, o in t.obs.items()},
            t.states,
            t.starts,
        )
    adv, _ = gae(
        buf.rewards, buf.values, buf.starts, last["target_0"].value[own], t.starts[own],
        cfg.gamma, cfg.gae_lambda,
    )  # fmt: skip
    t.learn()
    assert captured["data"] is buf
    assert torch.allclose(captured["data"].advantages, adv)
    assert np.isfinite(captured["metrics"]["losses/approx_kl"])
    t.close()


def test_truncation_bootstraps_from_the_state_after_the_last_step(tmp_path, monkeypatch):
    cfg = small()
    t = Trainer(cfg, tmp_path)
    with torch.no_grad():  # away from the initialisation, where the value barely varies
        for net in t.agents.networks.values():
            for p in net.parameters():
                p += 0.2 * torch.randn_like(p)
    record = {}
    real_rewards = t._rewards

    def spy(rewards, dec, infos, done):
        if done.any():
            record.update(rewards=rewards, dec=dec, infos=infos, before=dict(t.states))
        return real_rewards(rewards, dec, infos, done)

    monkeypatch.setattr(t, "_rewards", spy)
    t.collect()
    final = {
        a: {k: torch.from_numpy(v) for k, v in o.items()}
        for a, o in record["infos"]["final_observation"].items()
    }
    with torch.inference_mode():
        after = t.agents.act(final, {a: d.state for a, d in record["dec"].items()}, torch.zeros(2))
        before = t.agents.act(final, record["before"], torch.zeros(2))
    step = 2 * cfg.env.max_steps - 1  # the last step of the rollout's second episode
    for a in t.trained:
        stored = t.buffers[a].rewards[step]
        reward = torch.as_tensor(record["rewards"][a], dtype=torch.float32)
        assert torch.allclose(stored, reward + cfg.gamma * after[a].value, atol=1e-5), a
        wrong = reward + cfg.gamma * before[a].value
        assert not torch.allclose(stored, wrong, atol=1e-5), a  # the check has teeth
    t.close()


def test_metrics_record_every_update_once(tmp_path):
    _run(small(), tmp_path)
    rows = [json.loads(x) for x in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert [r["charts/update"] for r in rows] == [1, 2]


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        line = next(x for x in f if x.startswith("VmRSS:"))
    return int(line.split()[1]) / 1024


def test_refused_resumes_and_evaluations_leave_no_memory_behind(tmp_path):
    import gc

    from needsrl.experiments.evaluate import evaluate_run

    _run(small(), tmp_path)
    (tmp_path / "config.yaml").write_text(
        (tmp_path / "config.yaml").read_text().replace("max_steps: 20", "max_steps: 40")
    )
    gc.collect()
    start = _rss_mb()
    for _ in range(10):  # each used to leak its worlds' Bullet clients (~28 MB a world)
        with pytest.raises(ValueError, match="differs"):
            Trainer(small(num_envs=8), tmp_path, resume=True)
        with pytest.raises(ValueError, match="differs"):
            evaluate_run(tmp_path, episodes=25)
    gc.collect()
    assert _rss_mb() - start < 100, _rss_mb() - start


def test_a_resume_with_a_larger_budget_keeps_its_checkpoints_usable(tmp_path):
    from needsrl.experiments.evaluate import evaluate_run

    cfg = small(num_envs=4, sparring_fraction=0.5, select_every=1, select_episodes=2)
    _run(cfg, tmp_path)
    more = apply_overrides(cfg, {"total_env_steps": cfg.total_env_steps + cfg.env_steps_per_update})
    _run(more, tmp_path, resume=True)  # config.yaml now holds the larger budget
    for checkpoint in ("last", "best"):
        assert evaluate_run(tmp_path, episodes=2, target="evasive", checkpoint=checkpoint)


def test_a_frozen_target_must_match_this_runs_env_and_target_agent(tmp_path):
    _run(small(), tmp_path / "source")
    frozen = small(target="frozen", target_checkpoint=str(tmp_path / "source"))
    other = apply_overrides(frozen, {"target_agent.actor_mean": "linear"})
    with pytest.raises(ValueError, match="target_agent.actor_mean"):
        Trainer(other, tmp_path / "frozen")
    # How the frozen target learned does not change what it does: a run may differ there.
    learned_otherwise = apply_overrides(
        frozen, {"target_agent.action_log_prob": "clipped", "target_agent.detach_needs": False}
    )
    Trainer(learned_otherwise, tmp_path / "frozen").close()


def test_a_config_from_a_larger_machine_still_loads():
    from needsrl.training.config import TrainConfig

    assert TrainConfig(torch_threads=32).torch_threads == 32  # clamped to the cores at run


def test_a_worker_survives_a_refused_command():
    from needsrl.env.vector import VectorTrackingEnv

    env = VectorTrackingEnv(small().env, 2, workers=1, autoreset=False)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-5)
    obs, _ = env.reset(seed=1)  # the worker is still there
    assert obs["uav_0"]["vector"].shape[0] == 2
    env.close()
