"""The target's own entropy bonus (``TrainConfig.target_ent_coef``)."""

from __future__ import annotations

import pytest
import torch
from test_ppo import _metrics, train_small

from needsrl.training.config import TrainConfig
from needsrl.world.config import TARGET, UAV, UGV


def _first_update(folder) -> dict[str, dict[str, float]]:
    """The first update's losses by robot: its rollout does not depend on any update yet."""
    row = _metrics(folder)[0]
    out: dict[str, dict[str, float]] = {}
    for k, v in row.items():
        if k.startswith("losses/"):
            _, robot, name = k.split("/")
            out.setdefault(robot, {})[name] = v
    return out


def test_target_ent_coef_defaults_to_ent_coef_and_overrides_only_the_target():
    shared = TrainConfig(ent_coef=0.01)
    assert [shared.ent_coef_of(a) for a in (UAV, UGV, TARGET)] == [0.01, 0.01, 0.01]
    own = TrainConfig(ent_coef=0.01, target_ent_coef=0.0)
    assert [own.ent_coef_of(a) for a in (UAV, UGV, TARGET)] == [0.01, 0.01, 0.0]


@pytest.mark.parametrize("bad", [-0.1, -1.0])
def test_a_negative_target_ent_coef_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="target_ent_coef.*null or a number >= 0"):
        TrainConfig(target_ent_coef=bad)


def test_target_ent_coef_is_refused_for_a_target_that_does_not_train():
    with pytest.raises(ValueError, match="target_ent_coef.*null unless target is learn"):
        TrainConfig(target="evasive", target_ent_coef=0.0)


def test_the_target_loss_uses_its_own_coefficient_and_the_team_keeps_ent_coef(tmp_path):
    torch.set_num_threads(1)
    both = _first_update(train_small(tmp_path / "both", ent_coef=0.5, torch_threads=1))
    own = _first_update(
        train_small(tmp_path / "own", ent_coef=0.5, target_ent_coef=0.0, torch_threads=1)
    )
    none = _first_update(train_small(tmp_path / "none", ent_coef=0.0, torch_threads=1))
    # The team's first update is the same with or without the target's override ...
    assert own[UAV] == both[UAV] and own[UGV] == both[UGV]
    # ... and the target's is the one of a run with no entropy bonus at all.
    assert own[TARGET] == none[TARGET]
    assert own[TARGET] != both[TARGET]
