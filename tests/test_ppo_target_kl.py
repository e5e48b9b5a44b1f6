"""PPO's optional early stop on the approximate KL (``TrainConfig.target_kl``)."""

from __future__ import annotations

import pytest
import torch
from test_ppo import _metrics, small, train_small

from needsrl.configs import apply_overrides
from needsrl.training.config import TrainConfig


def _epochs(rows: list[dict]) -> set[float]:
    return {v for r in rows for k, v in r.items() if k.endswith("/epochs")}


def test_every_epoch_runs_without_target_kl_and_below_it(tmp_path):
    torch.set_num_threads(1)
    plain = _metrics(train_small(tmp_path / "plain", epochs=4, torch_threads=1))
    assert _epochs(plain) == {4.0}
    # A bound no update reaches changes nothing: the same run, metric for metric.
    loose = _metrics(train_small(tmp_path / "loose", epochs=4, torch_threads=1, target_kl=1e9))
    assert loose == plain


def test_a_tight_target_kl_stops_after_the_first_epoch(tmp_path):
    torch.set_num_threads(1)
    plain = _metrics(train_small(tmp_path / "plain", epochs=4, torch_threads=1))
    tight = _metrics(train_small(tmp_path / "tight", epochs=4, torch_threads=1, target_kl=1e-12))
    # The first epoch moves the policy (its second minibatch sees a KL above 0), so no
    # robot runs a second one, and the networks end elsewhere than with four epochs.
    assert _epochs(tight) == {1.0}
    assert tight[-1]["losses/uav_0/approx_kl"] != plain[-1]["losses/uav_0/approx_kl"]


@pytest.mark.parametrize("bad", [0.0, -0.01])
def test_target_kl_must_be_positive_or_null(bad):
    with pytest.raises(ValueError, match="target_kl"):
        apply_overrides(TrainConfig(), {"target_kl": bad})
    assert apply_overrides(TrainConfig(), {"target_kl": None}).target_kl is None
    assert small(target_kl=0.02).target_kl == 0.02
