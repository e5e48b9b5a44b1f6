"""The target's own learning rates (``TrainConfig.target_lr_scale``)."""

from __future__ import annotations

import pytest
import torch
from test_ppo import small

from needsrl.training.config import TrainConfig
from needsrl.training.trainer import Trainer
from needsrl.world.config import TARGET, UAV, UGV


def _flat(net: torch.nn.Module) -> torch.Tensor:
    return torch.nn.utils.parameters_to_vector(net.parameters()).detach().clone()


def test_the_scale_applies_to_the_target_only():
    cfg = TrainConfig(actor_lr=1e-3, critic_lr=1e-4, target_lr_scale=0.25)
    assert cfg.lrs_of(UAV) == cfg.lrs_of(UGV) == (1e-3, 1e-4)
    assert cfg.lrs_of(TARGET) == pytest.approx((2.5e-4, 2.5e-5))
    assert TrainConfig().lrs_of(TARGET) == TrainConfig().lrs_of(UAV)


@pytest.mark.parametrize("bad", [0.0, -0.5])
def test_a_scale_not_above_zero_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="target_lr_scale.*a number > 0"):
        TrainConfig(target_lr_scale=bad)


def test_the_scale_is_refused_for_a_target_that_does_not_train():
    with pytest.raises(ValueError, match="target_lr_scale.*1.0 unless target is learn"):
        TrainConfig(target="evasive", target_lr_scale=0.5)


def test_the_optimizers_take_the_scaled_rates_and_the_target_moves_less(tmp_path):
    torch.set_num_threads(1)
    moved = {}
    for scale in (1.0, 0.1):
        trainer = Trainer(small(target_lr_scale=scale, torch_threads=1), tmp_path / str(scale))
        lrs = {a: [g["lr"] for g in o.param_groups] for a, o in trainer.optimizers.items()}
        cfg = trainer.cfg
        assert lrs[UAV] == lrs[UGV] == [cfg.actor_lr, cfg.critic_lr]
        assert lrs[TARGET] == pytest.approx([cfg.actor_lr * scale, cfg.critic_lr * scale])
        nets = trainer.agents.networks
        before = {a: _flat(n) for a, n in nets.items()}
        trainer.train_update()
        moved[scale] = {a: float((_flat(n) - before[a]).norm()) for a, n in nets.items()}
        trainer.close()
    # Same seed, same first rollout: the team's first step is the same, the target's smaller.
    assert moved[0.1][UAV] == pytest.approx(moved[1.0][UAV])
    assert moved[0.1][TARGET] < 0.5 * moved[1.0][TARGET]
