"""One robot's recurrent PPO update: L = L^N + L^P + value and entropy terms (Eqs. 8-10).

Minibatches are whole sequences of ``seq_len`` steps. Each sequence starts from the LSTM
state the rollout had there, and the state is zeroed at episode starts inside it, exactly as
in the rollout, so on the first minibatch of the first epoch the recomputed log-probabilities
equal the rollout's and the probability ratio is exactly 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from needsrl.agents.networks import RobotNetwork
from needsrl.training.config import TrainConfig
from needsrl.training.rollout import RobotRollout

PER_STEP = ("actions", "log_probs", "advantages", "returns", "starts", "mate_predictions", "labels")
"""Per-step tensors that a rollout and its sequences share, by name."""


@dataclass
class Sequences:
    """A rollout cut into ``S = (T / L) * N`` sequences: tensors ``[L, S, ...]``."""

    obs: dict[str, torch.Tensor]
    actions: torch.Tensor
    log_probs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    starts: torch.Tensor
    mate_predictions: torch.Tensor
    labels: torch.Tensor
    init_states: tuple[torch.Tensor, torch.Tensor]
    """``[S, D]`` each."""

    def select(self, idx: torch.Tensor) -> Sequences:
        def pick(x: torch.Tensor) -> torch.Tensor:
            return x[:, idx]

        return Sequences(
            obs={k: pick(v) for k, v in self.obs.items()},
            **{f: pick(getattr(self, f)) for f in PER_STEP},
            init_states=(self.init_states[0][idx], self.init_states[1][idx]),
        )


def to_sequences(data: RobotRollout, seq_len: int) -> Sequences:
    """``[T, N, ...]`` -> ``[L, (T / L) * N, ...]``; sequence ``c * N + n`` is world n's c-th."""
    steps, n = data.rewards.shape
    chunks = steps // seq_len

    def cut(x: torch.Tensor) -> torch.Tensor:
        rest = x.shape[2:]
        return (
            x.reshape(chunks, seq_len, n, *rest).transpose(0, 1).reshape(seq_len, chunks * n, *rest)
        )

    h, c = data.init_states
    return Sequences(
        obs={k: cut(v) for k, v in data.obs.items()},
        **{f: cut(getattr(data, f)) for f in PER_STEP},
        init_states=(h.reshape(chunks * n, -1), c.reshape(chunks * n, -1)),
    )


def forward_sequences(
    net: RobotNetwork, seq: Sequences
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Replay sequences: log-probs, entropies, values ``[L, B]``, aligned needs ``[L, B, 3]``
    and the policy's mean action ``[L, B, 2]``.

    The same ``encode`` / ``decide`` pair as the rollout's, with the teammate's prediction
    the robot received at each step (stored in the rollout) in place of the live exchange.
    """
    length, b = seq.actions.shape[:2]
    features, prediction = net.encode_sequence(seq.obs, seq.init_states, seq.starts)
    own_shares = seq.obs["own_needs"][..., 3:6].reshape(length * b, 3)
    if "comm" in seq.obs:
        link = seq.obs["comm"][..., :1].reshape(length * b, 1)
    else:  # the target has no link
        link = torch.zeros(length * b, 1)
    dist, value, aligned = net.decide(
        features,
        prediction,
        own_shares,
        seq.mate_predictions.reshape(length * b, 3),
        link,
    )
    actions = seq.actions.reshape(length * b, 2)
    log_prob = dist.log_prob(actions).sum(-1).reshape(length, b)
    entropy = dist.entropy().sum(-1).reshape(length, b)
    mean = dist.mean.reshape(length, b, 2)
    return log_prob, entropy, value.reshape(length, b), aligned.reshape(length, b, 3), mean


def sequence_orders(
    data: RobotRollout, cfg: TrainConfig, generator: torch.Generator
) -> torch.Tensor:
    """A random order of the rollout's sequences for each epoch: ``[epochs, S]``.

    Drawn apart from :func:`ppo_update` so that the trainer can draw every robot's orders
    from its one generator, in a fixed order, before the updates run side by side.
    """
    steps, n = data.rewards.shape
    total = steps // cfg.seq_len * n
    return torch.stack([torch.randperm(total, generator=generator) for _ in range(cfg.epochs)])


def ppo_update(
    net: RobotNetwork,
    optimizer: torch.optim.Optimizer,
    data: RobotRollout,
    cfg: TrainConfig,
    orders: torch.Tensor,
    ent_coef: float | None = None,
) -> dict[str, float]:
    """Epochs of clipped PPO over whole sequences, in ``orders`` (from :func:`sequence_orders`);
    returns the update's mean metrics and ``losses/epochs``, the epochs run: with
    ``cfg.target_kl`` the epochs stop once one's mean approximate KL passes it (the orders
    are drawn for every epoch all the same, so the random streams do not depend on it).
    ``ent_coef`` is this robot's entropy bonus (``cfg.ent_coef_of(agent)``); None: ``cfg.ent_coef``."""
    ent_coef = cfg.ent_coef if ent_coef is None else ent_coef
    seqs = to_sequences(data, cfg.seq_len)
    total = seqs.actions.shape[1]
    size = total // cfg.minibatches
    train_needs = net.config.trains_predictor
    sums: dict[str, float] = {}
    count = 0
    mae, mae_count = 0.0, 0
    epochs_run, epoch_kl = 0, 0.0
    for epoch, order in enumerate(orders):
        if cfg.target_kl is not None and epoch > 0 and epoch_kl / cfg.minibatches > cfg.target_kl:
            break  # the last epoch moved the policy too far from the one that acted
        epochs_run, epoch_kl = epoch + 1, 0.0
        for m in range(cfg.minibatches):
            mb = seqs.select(order[m * size : (m + 1) * size])
            log_prob, entropy, value, aligned, mean = forward_sequences(net, mb)
            log_ratio = log_prob - mb.log_probs
            ratio = log_ratio.exp()
            adv = mb.advantages
            if cfg.norm_adv:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            pg_loss = torch.max(
                -adv * ratio, -adv * ratio.clamp(1 - cfg.clip_eps, 1 + cfg.clip_eps)
            ).mean()
            v_loss = 0.5 * (value - mb.returns).pow(2).mean()
            ent = entropy.mean()
            # Eq. 8: Huber loss of the aligned prediction. Shares lie in [0, 1], so with the
            # paper's delta = 1.5 every error is in the quadratic part: 0.5 * error^2.
            if train_needs:
                needs_loss = F.huber_loss(aligned, mb.labels, delta=net.config.huber_delta)
            else:
                needs_loss = torch.zeros(())
            loss = pg_loss + cfg.vf_coef * v_loss - ent_coef * ent + cfg.needs_coef * needs_loss
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                stats = {
                    "losses/policy_loss": pg_loss.item(),
                    "losses/value_loss": v_loss.item(),
                    "losses/entropy": ent.item(),
                    "losses/needs_loss": needs_loss.item(),
                    "losses/approx_kl": ((ratio - 1) - log_ratio).mean().item(),
                    "losses/clipfrac": ((ratio - 1).abs() > cfg.clip_eps).float().mean().item(),
                    "losses/grad_norm": float(grad_norm),
                    # A mean at the action box's edge is full speed whatever the robot sees;
                    # a tanh mean there passes ~no gradient and stays (BENCHMARKS, issue 9).
                    "losses/mean_at_edge": (mean.abs() >= 0.99).float().mean().item(),
                }
                if train_needs and epoch == 0:  # each sample once, before it is fit on
                    mae += (aligned - mb.labels).abs().mean().item()
                    mae_count += 1
            for k, v in stats.items():
                sums[k] = sums.get(k, 0.0) + v
            count += 1
            epoch_kl += stats["losses/approx_kl"]
    out = {k: v / count for k, v in sums.items()}
    out["losses/epochs"] = float(epochs_run)
    if train_needs:
        # The prediction's error beside the error of always predicting this rollout's mean
        # label (fit in-sample, so the baseline's best case): a predictor that learns only
        # the average scores no better than the baseline.
        labels = data.labels.reshape(-1, data.labels.shape[-1])
        out["losses/needs_mae"] = mae / max(mae_count, 1)
        out["losses/needs_mae_mean_label"] = (labels - labels.mean(0)).abs().mean().item()
    var = data.returns.var()
    out["losses/explained_variance"] = (
        float(1 - (data.returns - data.values).var() / var) if var > 0 else 0.0
    )
    return out
