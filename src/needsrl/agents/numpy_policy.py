"""A robot's trained decision path in plain NumPy, for batch-1 control on a robot.

PyTorch's per-operator overhead dominates a single decision of these small networks (about
1 ms per robot eagerly); the same arithmetic as NumPy matrix products takes a fraction of
that. :class:`NumpyPolicy` copies a :class:`RobotNetwork`'s weights and runs the same two
calls, ``encode`` then ``decide`` (mean action, optionally the value), in every needs mode;
:class:`TeamPolicy` runs all robots of one world with the team's same-step exchange of
predictions. The tests check both against the torch network to float32 precision.
"""

from __future__ import annotations

import math

import numpy as np

from needsrl.agents.config import needs_sources
from needsrl.agents.networks import LINK_POSE, MATE_NEEDS, MapCNN, RobotNetwork
from needsrl.agents.runtime import MATE


def _np(t) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32)


class _Conv:
    """A 3x3, stride-2, padding-1 convolution as one gather and one matrix product.

    Activations are channel-last ``[pixels, channels]`` flattened; the gather index maps
    every (output pixel, input channel, ky, kx) tap to its input value, or to a trailing
    zero for taps in the padding, and one more column to a trailing one, whose weight row
    is the bias (one NumPy call fewer than adding it).
    """

    def __init__(
        self, weight: np.ndarray, bias: np.ndarray, in_hw: tuple[int, int], channel_last: bool
    ) -> None:
        out_c, in_c, k, _ = weight.shape
        h, w = in_hw
        self.out_hw = ((h + 1) // 2, (w + 1) // 2)
        oy, ox, c, ky, kx = np.meshgrid(
            np.arange(self.out_hw[0]), np.arange(self.out_hw[1]), np.arange(in_c),
            np.arange(k), np.arange(k), indexing="ij",
        )  # fmt: skip
        y, x = oy * 2 + ky - 1, ox * 2 + kx - 1
        inside = (y >= 0) & (y < h) & (x >= 0) & (x < w)
        flat = (y * w + x) * in_c + c if channel_last else (c * h + y) * w + x
        zero = in_c * h * w
        index = np.where(inside, flat, zero).reshape(self.out_hw[0] * self.out_hw[1], -1)
        self.index = np.concatenate([index, np.full((len(index), 1), zero + 1)], 1)
        # [in_c * k * k + 1, out_c]: the taps' weights, then the bias
        self.weight = np.concatenate([weight.reshape(out_c, -1).T, bias[None]]).copy()

    def __call__(self, flat_in: np.ndarray) -> np.ndarray:
        """Flat input (plus the trailing zero and one) -> ``[pixels, out_c]`` after ReLU."""
        out = np.take(flat_in, self.index) @ self.weight
        return np.maximum(out, 0.0, out=out)


class _CNN:
    """The map CNN; its output is channel-last (the next layer's rows are permuted to match)."""

    def __init__(self, cnn: MapCNN, shape: tuple[int, int, int]) -> None:
        conv1, conv2 = cnn.net[0], cnn.net[2]
        self.c1 = _Conv(_np(conv1.weight), _np(conv1.bias), shape[1:], channel_last=False)
        self.c2 = _Conv(_np(conv2.weight), _np(conv2.bias), self.c1.out_hw, channel_last=True)
        pixels, channels = self.c2.out_hw[0] * self.c2.out_hw[1], conv2.out_channels
        # Our feature p * C + c is torch's flattened feature c * P + p.
        p, c = np.meshgrid(np.arange(pixels), np.arange(channels), indexing="ij")
        self.torch_order = (c * pixels + p).reshape(-1)
        # Flat inputs of both layers with the trailing zero (padding taps) and one (bias);
        # reused across calls (one instance per control loop), which saves allocations.
        self.in1 = np.zeros(int(np.prod(shape)) + 2, np.float32)
        p1 = self.c1.out_hw[0] * self.c1.out_hw[1]
        self.in2 = np.zeros(p1 * conv1.out_channels + 2, np.float32)
        self.in1[-1] = self.in2[-1] = 1.0
        self.out1 = self.in2[:-2].reshape(p1, conv1.out_channels)
        self.mm1 = np.empty_like(self.out1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.in1[:-2] = x.reshape(-1)
        # np.take beats fancy indexing for the first layer's large gather on this machine.
        h1 = np.matmul(np.take(self.in1, self.c1.index), self.c1.weight, out=self.mm1)
        np.maximum(h1, 0.0, out=self.out1)
        return self.c2(self.in2).reshape(-1)


def _linear(layer) -> tuple[np.ndarray, np.ndarray]:
    return _np(layer.weight).T.copy(), _np(layer.bias)


def _softmax3(x: list[float]) -> np.ndarray:
    """Softmax of three Python floats, in Python (cheaper than NumPy at this size)."""
    m = max(x)
    e = [math.exp(v - m) for v in x]
    total = e[0] + e[1] + e[2]
    return np.array([e[0] / total, e[1] / total, e[2] / total], np.float32)


def _softmax(x: np.ndarray) -> np.ndarray:
    # The ufuncs' own reduce: ndarray.max / .sum add a Python layer, costly at this size.
    e = np.exp(x - np.maximum.reduce(x))
    return e / np.add.reduce(e)


def _constant(source: str, override: np.ndarray | None, fixed: np.ndarray) -> np.ndarray | None:
    """None for a live needs input, else the constant that replaces it (zeros or shares)."""
    if source == "live":
        return None
    if source == "zero":
        return np.zeros(3, np.float32)
    return np.asarray(fixed if override is None else override, np.float32)


class NumpyPolicy:
    """One robot's network for one world at a time: ``encode`` then ``decide``.

    ``fixed_own`` / ``fixed_others`` (share vectors ``[3]``) are the evaluation-time
    interventions of :class:`needsrl.agents.networks.FixedNeeds`. It keeps scratch buffers
    between calls: use one instance per control loop (thread).
    """

    def __init__(
        self,
        net: RobotNetwork,
        obs_shapes: dict[str, tuple[int, ...]],
        fixed_own: np.ndarray | None = None,
        fixed_others: np.ndarray | None = None,
    ) -> None:
        cfg = self.config = net.config
        self.team = net.team
        self.cnn = _CNN(net.map_cnn, obs_shapes["map"])
        self.mate_cnn = _CNN(net.mate_cnn, obs_shapes["comm_map"]) if net.mate_cnn else None
        first, self.mlp1 = _linear(net.mlp[0]), _linear(net.mlp[2])
        if self.mate_cnn is not None:
            self.mate_zeros = np.zeros(len(self.mate_cnn.torch_order), np.float32)
        # Rows of the first MLP layer follow the torch input blocks (map features, vector,
        # needs, then the teammate's map features and the link and pose); our CNN features
        # come channel-last, so their rows are permuted.
        n_map, n_vec, n_needs = net.blocks[:3]
        rows = [self.cnn.torch_order, n_map + np.arange(n_vec + n_needs)]
        if self.mate_cnn is not None:
            start = n_map + n_vec + n_needs
            n_mate = len(self.mate_cnn.torch_order)
            rows += [start + self.mate_cnn.torch_order, start + n_mate + np.arange(net.blocks[4])]
        # The first layer's bias is its last row, read by a trailing one in the input.
        w0, b0 = first[0][np.concatenate(rows)], first[1]
        self.w0 = np.concatenate([w0, b0[None]]).astype(np.float32)
        self.one = np.ones(1, np.float32)
        self.needs_zeros = np.zeros(n_needs, np.float32)
        lstm = net.lstm
        d = self.dim = cfg.feature_dim
        # One tanh for all four gates, sigmoid(z) = (1 + tanh(z / 2)) / 2: the halving of the
        # sigmoid gates (i, f, o; not g) is folded into their weights.
        scale = np.repeat(np.array([0.5, 0.5, 1.0, 0.5], np.float32), d)
        w = np.concatenate([_np(lstm.weight_ih).T, _np(lstm.weight_hh).T])
        b = _np(lstm.bias_ih) + _np(lstm.bias_hh)
        self.w_lstm = (np.concatenate([w, b[None]]) * scale).astype(np.float32)  # bias last
        # Everything after the LSTM reads the layer-normalised features through one matrix:
        # the feature rows of the three predictors' first layers, the actor's and the
        # critic's, with the LayerNorm's scale and shift folded in
        # (LN(h) @ W = ((h - m) / s) @ (g W) + b W). ``encode``'s features are these
        # first-layer pre-activations.
        heads = [(_linear(h[0]), _linear(h[2])) for h in net.predictor.heads]
        self.actor = [_linear(net.actor[i]) for i in (0, 2, 4)]
        self.tanh_mean = cfg.actor_mean == "tanh"
        self.critic = [_linear(net.critic[i]) for i in (0, 2, 4)]
        first = [w[:d] for (w, _), _ in heads] + [self.actor[0][0][:d], self.critic[0][0][:d]]
        feat_w = np.concatenate(first, axis=1)
        feat_b = np.concatenate([b for (_, b), _ in heads] + [self.actor[0][1], self.critic[0][1]])
        gain, shift = _np(net.norm.weight), _np(net.norm.bias)
        self.feat_w = (gain[:, None] * feat_w).astype(np.float32)
        self.feat_b = (feat_b + shift @ feat_w).astype(np.float32)
        self.norm_eps = float(net.norm.eps)
        hidden, width = cfg.predictor_hidden, self.actor[0][0].shape[1]
        self.split = np.cumsum([hidden, hidden, hidden, width])
        # Rows of each predictor's first layer that read the previous predictors' outputs.
        self.chain = [w[d:] for (w, _), _ in heads]
        self.head_out = [(w[:, 0].copy(), float(b[0])) for _, (w, b) in heads]
        self.align = None
        if net.alignment is not None:
            self.align = [_linear(net.alignment.net[0]), _linear(net.alignment.net[2])]
        self.actor_needs = self.actor[0][0][d:].copy()  # rows of the own / others inputs
        self.critic_needs = self.critic[0][0][d:].copy()
        config_fixed = _np(net.fixed_shares)
        own_src, others_src = needs_sources(cfg, fixed_own is not None, fixed_others is not None)
        self.own_fixed = _constant(own_src, fixed_own, config_fixed)
        self.others_fixed = _constant(others_src, fixed_others, config_fixed)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(self.dim, np.float32), np.zeros(self.dim, np.float32)

    def encode(
        self, obs: dict[str, np.ndarray], state: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray]:
        """``(features, new LSTM state, this robot's prediction [3])`` for one observation."""
        needs = obs["own_needs"][:3]
        if self.mate_cnn is not None:
            needs = np.concatenate([needs, obs["comm"][MATE_NEEDS]])
        if not self.config.reads_own_needs:
            needs = self.needs_zeros
        parts = [self.cnn(obs["map"]), obs["vector"], needs]
        if self.mate_cnn is not None:
            link = obs["comm"][0]
            # Unlinked, the teammate's features are multiplied by 0: skip its CNN.
            mate = self.mate_zeros
            if link:
                mate = self.mate_cnn(obs["comm_map"])
                mate = mate if link == 1.0 else mate * link
            parts += [mate, obs["comm"][LINK_POSE]]
        x = np.maximum(np.concatenate([*parts, self.one]) @ self.w0, 0.0)
        w1, b1 = self.mlp1
        x = np.maximum(x @ w1 + b1, 0.0)
        h, c = state
        t = np.tanh(np.concatenate([x, h, self.one]) @ self.w_lstm)
        s, d = t * 0.5 + 0.5, self.dim  # the sigmoid gates; slices: np.split is slow here
        c = s[d : 2 * d] * c + s[:d] * t[2 * d : 3 * d]
        h = s[3 * d :] * np.tanh(c)
        # Scalars as Python floats: NumPy's scalar arithmetic costs a microsecond a call.
        centred = h - float(np.add.reduce(h)) / d
        inv_std = 1.0 / math.sqrt(float(centred @ centred) / d + self.norm_eps)
        features = (centred @ self.feat_w) * inv_std + self.feat_b
        a, b = self.split[0], self.split[1]
        outs: list[float] = []
        for k, z in enumerate((features[:a], features[a:b], features[b : self.split[2]])):
            for j, out in enumerate(outs):  # the previous predictors' outputs
                z = z + out * self.chain[k][j]
            w2, b2 = self.head_out[k]
            outs.append(float(np.maximum(z, 0.0) @ w2) + b2)
        return features, (h, c), _softmax3(outs)

    def decide(
        self,
        features: np.ndarray,
        prediction: np.ndarray,
        own_shares: np.ndarray,
        mate_prediction: np.ndarray | None = None,
        link: float = 0.0,
        with_value: bool = False,
    ) -> tuple[np.ndarray, float | None]:
        """``(mean action [2], value or None)``. ``mate_prediction`` is the teammate's
        ``encode`` output of the same step (ignored unless linked and on the team)."""
        aligned = prediction
        if self.align is not None:
            link_v = np.float32(link)
            mate = np.zeros(3, np.float32) if mate_prediction is None else mate_prediction
            z = np.concatenate([prediction, mate * link_v, [link_v]]).astype(np.float32)
            (w1, b1), (w2, b2) = self.align
            aligned = _softmax(np.log(prediction + 1e-6) + np.maximum(z @ w1 + b1, 0.0) @ w2 + b2)
        own_in = own_shares if self.own_fixed is None else self.own_fixed
        others_in = aligned if self.others_fixed is None else self.others_fixed
        needs = np.concatenate([own_in, others_in])
        a_end = self.split[3]
        z = np.tanh(features[self.split[2] : a_end] + needs @ self.actor_needs)
        (w2, b2), (w3, b3) = self.actor[1:]
        action = np.tanh(z @ w2 + b2) @ w3 + b3
        if self.tanh_mean:
            action = np.tanh(action)
        if not with_value:
            return action, None
        z = np.tanh(features[a_end:] + needs @ self.critic_needs)
        (w2, b2), (w3, b3) = self.critic[1:]
        return action, float((np.tanh(z @ w2 + b2) @ w3 + b3)[0])


class TeamPolicy:
    """All robots of one world, batch 1: each encodes, UAV and UGV swap their predictions
    of this step (while linked), then each decides; mean actions."""

    def __init__(self, policies: dict[str, NumpyPolicy]) -> None:
        self.policies = dict(policies)
        self.states = {a: p.initial_state() for a, p in self.policies.items()}

    def reset(self) -> None:
        """A new episode: every LSTM state back to zeros."""
        self.states = {a: p.initial_state() for a, p in self.policies.items()}

    def __call__(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """One world's observations per agent -> its mean action ``[2]`` per agent."""
        encoded = {}
        for a, policy in self.policies.items():
            encoded[a] = policy.encode(obs[a], self.states[a])
            self.states[a] = encoded[a][1]
        actions = {}
        for a, policy in self.policies.items():
            features, _, prediction = encoded[a]
            mate = MATE.get(a)
            link = float(obs[a]["comm"][0]) if "comm" in obs[a] else 0.0
            mate_pred = encoded[mate][2] if mate in encoded else None
            actions[a], _ = policy.decide(
                features, prediction, obs[a]["own_needs"][3:6], mate_pred, link
            )
        return actions
