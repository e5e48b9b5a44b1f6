"""PPO's optional early stop on the approximate KL (``TrainConfig.target_kl``)."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch
from test_ppo import _metrics, small, train_small

from needsrl.configs import apply_overrides
from needsrl.training.config import TrainConfig
from needsrl.training.ppo import ppo_update, sequence_orders
from needsrl.training.trainer import Trainer


def _epochs(rows: list[dict]) -> set[float]:
    return {v for r in rows for k, v in r.items() if k.endswith("/epochs")}


def test_every_epoch_runs_without_target_kl_and_below_it(tmp_path):
    torch.set_num_threads(1)
    plain = _metrics(train_small(tmp_path / "plain", epochs=4, torch_threads=1))
    assert _epochs(plain) == {4.0}
    # A bound no update reaches changes nothing: the same run, metric for metric.
    loose = _metrics(train_small(tmp_path / "loose", epochs=4, torch_threads=1, target_kl=1e9))
    assert loose == plain


def test_epochs_stop_after_the_first_whose_mean_kl_passes_target_kl(tmp_path):
    torch.set_num_threads(1)
    trainer = Trainer(small(epochs=4, torch_threads=1), tmp_path)
    trainer.collect()
    a = "uav_0"
    buf = trainer.buffers[a]
    noise = torch.Generator().manual_seed(0)  # advantages that move the policy
    buf.advantages = torch.randn(buf.rewards.shape, generator=noise)
    buf.returns = torch.randn(buf.rewards.shape, generator=noise)
    orders = sequence_orders(buf, trainer.cfg, torch.Generator().manual_seed(1))  # [4, S]

    def update(rows: int, target_kl: float | None) -> tuple[dict, torch.nn.Module]:
        """PPO from the same start: ``rows`` of the epoch orders, at ``target_kl``."""
        net, opt = copy.deepcopy((trainer.agents.networks[a], trainer.optimizers[a]))
        cfg = dataclasses.replace(trainer.cfg, epochs=rows, target_kl=target_kl)
        return ppo_update(net, opt, buf, cfg, orders[:rows]), net

    kl_first = update(1, None)[0]["losses/approx_kl"]  # the first epoch's mean
    kl_second = 2 * update(2, None)[0]["losses/approx_kl"] - kl_first
    assert kl_second > kl_first > 0  # the second epoch starts further from the acting policy
    bound = (kl_first + kl_second) / 2  # passed by the second epoch's mean, not the first's
    stopped, net = update(4, bound)
    _, two = update(2, None)
    _, four = update(4, None)
    assert stopped["losses/epochs"] == 2.0
    same = [torch.equal(p, q) for p, q in zip(net.parameters(), two.parameters(), strict=True)]
    assert all(same)  # exactly the networks of two epochs
    assert not all(
        torch.equal(p, q) for p, q in zip(net.parameters(), four.parameters(), strict=True)
    )
    trainer.close()


@pytest.mark.parametrize("bad", [0.0, -0.01, float("inf")])
def test_target_kl_must_be_positive_or_null(bad):
    with pytest.raises(ValueError, match="target_kl"):
        apply_overrides(TrainConfig(), {"target_kl": bad})
    assert apply_overrides(TrainConfig(), {"target_kl": None}).target_kl is None
    assert small(target_kl=0.02).target_kl == 0.02
