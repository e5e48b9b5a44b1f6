"""The opponent pool: frozen past networks of each side play in their own worlds."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_ppo import small

from needsrl.configs import InputError, apply_overrides
from needsrl.training.config import TrainConfig
from needsrl.training.sparring import PAST_TARGET, PAST_TEAM, SELF_PLAY
from needsrl.training.trainer import Trainer


def pool_config(**overrides) -> TrainConfig:
    base = dict(num_envs=8, sparring_fraction=0.0, target_sparring_fraction=0.0)
    base.update(pool_fraction=0.25, pool_every=1, pool_size=2)
    base.update(overrides)
    return small(**base)


def test_pool_worlds_and_the_columns_each_side_learns_from(tmp_path):
    t = Trainer(pool_config(), tmp_path)
    assert t.worlds.kinds.tolist() == [SELF_PLAY] * 4 + [PAST_TEAM] * 2 + [PAST_TARGET] * 2
    assert t.buffers["uav_0"].rewards.shape[1] == 6  # not where a past team plays
    assert t.buffers["target_0"].rewards.shape[1] == 6  # not where a past target plays
    assert len(t.opponents.snapshots) == 1  # the initial networks
    t.close()


def test_the_env_gets_the_frozen_sides_actions_and_learning_leaves_them_frozen(tmp_path):
    t = Trainer(pool_config(), tmp_path)
    initial = {k: v.clone() for k, v in t.opponents.snapshots[0]["target_0"].items()}
    sent, frozen_out = [], []
    real_step, real_act = t.env.step, t.opponents.act

    def recording_act(obs, starts):
        out = real_act(obs, starts)
        frozen_out.append({a: (w.copy(), x.copy()) for a, (w, x) in out.items()})
        return out

    def recording_step(actions):
        sent.append({a: np.array(v) for a, v in actions.items()})
        return real_step(actions)

    t.opponents.act, t.env.step = recording_act, recording_step
    stats = t.train_update()
    assert len(sent) == len(frozen_out) == t.cfg.rollout_steps
    for step, out in zip(sent, frozen_out, strict=True):
        assert sorted(out) == ["target_0", "uav_0", "ugv_0"]
        for a, (worlds, actions) in out.items():
            np.testing.assert_array_equal(step[a][worlds], actions)
    assert list(frozen_out[0]["target_0"][0]) == [6, 7]
    assert list(frozen_out[0]["uav_0"][0]) == [4, 5]
    # The learners changed; the snapshot the frozen target plays from did not.
    for k, v in initial.items():
        assert torch.equal(t.opponents.snapshots[0]["target_0"][k], v)
    learner = t.agents.networks["target_0"].state_dict()
    assert any(not torch.equal(learner[k], v) for k, v in initial.items())
    assert len(t.opponents.snapshots) == 2  # pool_every=1: one more after the update
    for suffix in ("_past_team", "_past_target"):
        assert np.isfinite(stats[f"charts/team_return{suffix}"])
    t.close()


def test_the_pool_keeps_the_newest_snapshots(tmp_path):
    t = Trainer(pool_config(), tmp_path)
    t.run(progress=False)  # 2 updates: initial + 2 snapshots, size 2 keeps the last two
    snaps = t.opponents.snapshots
    assert len(snaps) == 2
    now = t.agents.networks["uav_0"].state_dict()
    assert all(torch.equal(snaps[-1]["uav_0"][k], v) for k, v in now.items())
    t.close()


def test_a_resume_restores_the_pools_snapshots(tmp_path):
    cfg = pool_config(pool_size=3)
    half = apply_overrides(cfg, {"total_env_steps": cfg.env_steps_per_update})
    first = Trainer(half, tmp_path)
    first.run(progress=False)
    first.close()
    resumed = Trainer(cfg, tmp_path, resume=True)
    assert len(resumed.opponents.snapshots) == 2  # the initial networks and update 1's
    resumed.close()


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"pool_fraction": 0.5}, "pool_fraction"),
        (
            {"pool_fraction": 0.3, "sparring_fraction": 0.25, "target_sparring_fraction": 0.25},
            "target_sparring_fraction",
        ),
        ({"pool_every": 0}, "pool_every"),
        ({"pool_size": 0}, "pool_size"),
    ],
)
def test_bad_pool_settings_are_refused_by_name(fields, field):
    with pytest.raises(InputError, match=field):
        TrainConfig(**fields)


def test_every_side_keeps_a_world_of_its_own():
    cfg = TrainConfig(
        num_envs=2, sparring_fraction=0.0, target_sparring_fraction=0.0, pool_fraction=0.45
    )
    assert cfg.pool_worlds == 0  # (2 - 0 - 1) // 2: no room for a pair
    assert TrainConfig(target="evasive", pool_fraction=0.25).pool_worlds == 0
    both = TrainConfig(pool_fraction=0.125, target_sparring_fraction=0.25)
    assert both.pool_worlds == 4  # beside 8 + 8 sparring worlds


def test_a_checkpoint_older_than_a_field_takes_its_default(tmp_path):
    """A field added after a checkpoint was written counts as its default there (the
    behaviour before it existed); a real difference is still refused."""
    from needsrl.training.checkpoint import load_checkpoint, save_checkpoint

    cfg = small()
    t = Trainer(cfg, tmp_path)
    t.run(progress=False)
    t.close()
    data = load_checkpoint(tmp_path / "checkpoint.pt", kind="resume")
    for field in ("pool_fraction", "pool_every", "pool_size"):
        del data["config"][field]
    del data["config"]["env"]["target_knows_pursuers"]
    data.pop("format")
    save_checkpoint(tmp_path / "checkpoint.pt", data)
    Trainer(cfg, tmp_path, resume=True).close()
    with pytest.raises(InputError, match="differs in pool_size"):
        Trainer(apply_overrides(cfg, {"pool_size": 3}), tmp_path, resume=True)
