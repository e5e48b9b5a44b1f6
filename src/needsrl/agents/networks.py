"""One robot's needs-guided network (paper: "Network Architecture", Fig. 2).

Observation encoder (CNN over the semantic map -> 2-layer MLP -> LSTM cell), need prediction
module (existence -> relatedness -> growth predictors, chained), Needs Alignment Net (team
robots) and the decision module (actor and critic, 2-layer MLPs of 42 then 100 units).
Every robot owns one :class:`RobotNetwork`; no parameters are shared between robots.

One decision step is two calls, the same in the runtime, the PPO update and the NumPy path:
``encode(obs, state, starts) -> features, state, prediction``, then (after the team has
swapped predictions) ``decide(features, prediction, own shares, mate's prediction, link)
-> policy, value, aligned prediction``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from gymnasium import spaces
from torch import nn
from torch.distributions import Normal

from needsrl.agents.config import AgentConfig, needs_sources
from needsrl.env.spaces import COMM

LSTMState = tuple[torch.Tensor, torch.Tensor]


NEEDS_DIM = {False: 3, True: 9}
"""Width of the encoder's needs block: own raw needs, plus (team) the teammate's raw needs
and shares from ``comm``."""
MATE_NEEDS = [i for i, name in enumerate(COMM) if name.startswith(("mate_N_", "mate_share_"))]
"""Columns of ``comm`` with the teammate's needs (raw, then shares)."""
LINK_POSE = [i for i, name in enumerate(COMM) if i not in MATE_NEEDS]
"""Columns of ``comm`` with the link flag and the teammate's pose (offset, heading)."""


@dataclass(frozen=True)
class FixedNeeds:
    """An evaluation-time intervention: share vectors ``[3]`` fixed in the decision input.

    ``own`` replaces the robot's own shares, ``others`` the aligned prediction of the
    other side's (Fig. 3b and 3a); None leaves that input to the needs mode.
    """

    own: torch.Tensor | None = None
    others: torch.Tensor | None = None


class MapCNN(nn.Module):
    """Two stride-2 convolutions over a one-hot map ``[B, C, H, W]``, flattened.

    Flattening (no pooling) keeps where things are in the map, e.g. where the target is.
    """

    def __init__(self, shape: tuple[int, int, int], channels: tuple[int, int]) -> None:
        super().__init__()
        c, h, w = shape
        self.net = nn.Sequential(
            nn.Conv2d(c, channels[0], 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(channels[0], channels[1], 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        self.out_dim = (
            channels[1] * math.ceil(math.ceil(h / 2) / 2) * math.ceil(math.ceil(w / 2) / 2)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class NeedPredictor(nn.Module):
    """Three chained predictors: each sees the features and the previous predictors' outputs.

    Returns need shares ``[B, 3]`` (E, R, G) from a softmax over the three outputs, so they
    are non-negative and sum to 1 ("a need share of 1").
    """

    def __init__(self, feature_dim: int, hidden: int) -> None:
        super().__init__()
        self.heads = nn.ModuleList(
            nn.Sequential(nn.Linear(feature_dim + k, hidden), nn.ReLU(), nn.Linear(hidden, 1))
            for k in range(3)
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        outputs: list[torch.Tensor] = []
        for head in self.heads:
            outputs.append(head(torch.cat([features, *outputs], dim=-1)))
        return torch.softmax(torch.cat(outputs, dim=-1), dim=-1)


class NeedsAlignment(nn.Module):
    """Merges a robot's prediction with its teammate's (when linked) into the aligned one.

    Residual in log space: with no teammate input it starts as the identity of the robot's
    own prediction and learns corrections.
    """

    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(7, hidden), nn.ReLU(), nn.Linear(hidden, 3))
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)

    def forward(self, own: torch.Tensor, mate: torch.Tensor, link: torch.Tensor) -> torch.Tensor:
        x = torch.cat([own, mate * link, link], dim=-1)
        return torch.softmax(torch.log(own + 1e-6) + self.net(x), dim=-1)


def _init_weights(module: nn.Module) -> None:
    """Orthogonal weights (gain sqrt 2) and zero biases for every layer of ``module``.

    PyTorch's default initialisation shrinks the signal's variance about threefold per
    layer, so after the CNN, the MLP and the LSTM the features varied by less than 1% across
    observations and the actor's output was the same in every state; orthogonal layers keep
    the variation (as CleanRL's ``layer_init``). Output layers are set by their owners after.
    """
    for m in module.modules():
        if isinstance(m, (nn.Linear, nn.Conv2d)):
            nn.init.orthogonal_(m.weight, math.sqrt(2))
            nn.init.zeros_(m.bias)
        elif isinstance(m, nn.LSTMCell):
            nn.init.orthogonal_(m.weight_ih)
            nn.init.orthogonal_(m.weight_hh)
            nn.init.zeros_(m.bias_ih)
            nn.init.zeros_(m.bias_hh)


class ClippedNormal(Normal):
    """A Gaussian over actions that the env clips to the box [-1, 1]: ``log_prob`` is that
    of the executed action, the tail mass beyond a bound for a sample at or past it.

    With the density instead, a clipped sample that did well pulls the mean toward itself,
    past the edge, though any point past the edge gives the same action: the mean drifts
    out of the box and stays there (the collapse of BENCHMARKS.md, issue 9). The tail
    mass's gradient fades as the mean moves past the bound (Fujita & Maeda, 2018, "Clipped
    Action Policy Gradient"), which an unbounded mean (``actor_mean: linear``) can do; a
    tanh-bounded one never passes it, so there the pull toward the edge does not fade.
    ``entropy`` stays the Gaussian's.
    """

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        below = torch.special.log_ndtr((-1.0 - self.loc) / self.scale)  # log P(sample <= -1)
        above = torch.special.log_ndtr((self.loc - 1.0) / self.scale)  # log P(sample >= 1)
        inside = super().log_prob(value)
        return torch.where(value <= -1.0, below, torch.where(value >= 1.0, above, inside))


def _mlp(inp: int, hidden: tuple[int, int], out: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(inp, hidden[0]),
        nn.Tanh(),
        nn.Linear(hidden[0], hidden[1]),
        nn.Tanh(),
        nn.Linear(hidden[1], out),
    )


class RobotNetwork(nn.Module):
    """Encoder, need predictor, optional alignment net, actor and critic of one robot.

    The encoder's MLP reads, each as a block of its own: the map's CNN features, the vector
    observation, the needs (the robot's raw N_E, N_R, N_G and, for the team, the teammate's
    raw needs and shares from ``comm``; zeros unless ``config.reads_own_needs``) and, for
    the team, the teammate's map features and ``comm``'s link flag and teammate pose (which
    register the teammate's map, sent in the teammate's frame).

    The Gaussian actor's mean is ``tanh``-bounded to the action box [-1, 1] (or, with
    ``actor_mean: linear``, unbounded); samples may fall outside the box and the env clips
    them (log-probabilities are the density at the unclipped sample, or, with
    ``action_log_prob: clipped``, those of the clipped action: :class:`ClippedNormal`).
    """

    def __init__(self, obs_space: spaces.Dict, config: AgentConfig, team: bool) -> None:
        super().__init__()
        self.config, self.team = config, team
        self.map_cnn = MapCNN(obs_space["map"].shape, config.cnn_channels)
        self.mate_cnn: MapCNN | None = None
        blocks = [self.map_cnn.out_dim, obs_space["vector"].shape[0], NEEDS_DIM[team]]
        if team:  # the teammate's map and pose arrive over the link
            self.mate_cnn = MapCNN(obs_space["comm_map"].shape, config.cnn_channels)
            blocks += [self.mate_cnn.out_dim, len(LINK_POSE)]
        self.blocks = blocks
        d = config.feature_dim
        self.mlp = nn.Sequential(
            nn.Linear(sum(blocks), config.mlp_hidden),
            nn.ReLU(),
            nn.Linear(config.mlp_hidden, d),
            nn.ReLU(),
        )
        self.lstm = nn.LSTMCell(d, d)
        self.norm = nn.LayerNorm(d)
        self.predictor = NeedPredictor(d, config.predictor_hidden)
        self.alignment = NeedsAlignment(config.predictor_hidden) if team else None
        self.actor = _mlp(d + 6, config.decision_hidden, 2)
        self.critic = _mlp(d + 6, config.decision_hidden, 1)
        self.log_std = nn.Parameter(torch.full((2,), config.init_log_std))
        for part in (self.map_cnn, self.mate_cnn, self.mlp, self.lstm, self.predictor):
            if part is not None:
                _init_weights(part)
        # Each input block of the MLP gets its own orthogonal columns: with one matrix the
        # 11-14 vector features, where the target's offset is, would weigh ~1/50 of the 576
        # map features, and the few needs inputs less still.
        first = self.mlp[0].weight.data
        for block in torch.split(first, blocks, dim=1):
            nn.init.orthogonal_(block, math.sqrt(2))
        _init_weights(self.actor)
        _init_weights(self.critic)
        nn.init.orthogonal_(self.actor[-1].weight, 0.01)
        nn.init.zeros_(self.actor[-1].bias)
        nn.init.orthogonal_(self.critic[-1].weight, 1.0)
        nn.init.zeros_(self.critic[-1].bias)
        fixed = torch.tensor(config.fixed_shares or (0.0, 0.0, 0.0), dtype=torch.float32)
        self.register_buffer("fixed_shares", fixed)

    # --- encoder -----------------------------------------------------------------------
    def initial_state(self, batch: int) -> LSTMState:
        d = self.config.feature_dim
        return torch.zeros(batch, d), torch.zeros(batch, d)

    def embed(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Non-recurrent part of the encoder, for any batch ``[B, ...]``: the MLP's output."""
        needs = obs["own_needs"][:, :3]
        if self.mate_cnn is not None:
            needs = torch.cat([needs, obs["comm"][:, MATE_NEEDS]], dim=-1)
        if not self.config.reads_own_needs:
            needs = torch.zeros_like(needs)
        parts = [self.map_cnn(obs["map"].float()), obs["vector"], needs]
        if self.mate_cnn is not None:
            link = obs["comm"][:, :1]
            parts += [self.mate_cnn(obs["comm_map"].float()) * link, obs["comm"][:, LINK_POSE]]
        return self.mlp(torch.cat(parts, dim=-1))

    def recur(self, x: torch.Tensor, state: LSTMState, starts: torch.Tensor) -> LSTMState:
        """One LSTM step; ``starts [B]`` (1 at an episode's first step) zero the state first."""
        keep = (1.0 - starts).unsqueeze(-1)
        return self.lstm(x, (state[0] * keep, state[1] * keep))

    def features(self, h: torch.Tensor) -> torch.Tensor:
        """The encoded features that the heads see: the LSTM output, layer-normalised.

        The LSTM's output varies by a few hundredths across observations (its gates halve
        the signal twice); unnormalised, the actor's output barely depended on the state and
        its gradient was almost all in a constant direction.
        """
        return self.norm(h)

    def encode(
        self, obs: dict[str, torch.Tensor], state: LSTMState, starts: torch.Tensor
    ) -> tuple[torch.Tensor, LSTMState, torch.Tensor]:
        """One step for ``B`` worlds: features ``[B, D]``, the new LSTM state, and this
        robot's prediction of the other side's need shares ``[B, 3]``."""
        state = self.recur(self.embed(obs), state, starts)
        features = self.features(state[0])
        return features, state, self.predict_needs(features)

    def encode_sequence(
        self, obs: dict[str, torch.Tensor], state: LSTMState, starts: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``L`` steps of ``B`` sequences at once (PPO): obs ``[L, B, ...]``, ``starts
        [L, B]`` -> features ``[L * B, D]`` and predictions ``[L * B, 3]``, time-major."""
        length, b = starts.shape
        flat = {k: v.reshape(length * b, *v.shape[2:]) for k, v in obs.items()}
        x = self.embed(flat).reshape(length, b, -1)  # the CNN and MLP run once for all steps
        hs = []
        for t in range(length):
            state = self.recur(x[t], state, starts[t])
            hs.append(state[0])
        features = self.features(torch.stack(hs).reshape(length * b, -1))
        return features, self.predict_needs(features)

    # --- needs -------------------------------------------------------------------------
    def predict_needs(self, features: torch.Tensor) -> torch.Tensor:
        """This robot's prediction of the other side's need shares ``[B, 3]``."""
        return self.predictor(features)

    def align(self, own: torch.Tensor, mate: torch.Tensor, link: torch.Tensor) -> torch.Tensor:
        """Aligned prediction (team); the target has no teammate and uses its own."""
        if self.alignment is None:
            return own
        return self.alignment(own, mate, link)

    def needs_inputs(
        self, own_shares: torch.Tensor, others: torch.Tensor, fixed: FixedNeeds | None = None
    ) -> torch.Tensor:
        """The decision module's needs inputs ``[B, 6]``: own shares, then the others'.

        Each is live, fixed or zero (:func:`needs_sources`); ``fixed`` is an evaluation-time
        intervention that overrides the config's.
        """
        fixed = fixed or FixedNeeds()
        own_src, others_src = needs_sources(
            self.config, fixed.own is not None, fixed.others is not None
        )
        if self.config.detach_needs:
            others = others.detach()

        def pick(source: str, live: torch.Tensor, value: torch.Tensor | None) -> torch.Tensor:
            if source == "live":
                return live
            if source == "zero":
                return torch.zeros_like(live)
            return (self.fixed_shares if value is None else value).expand_as(live)

        return torch.cat(
            [pick(own_src, own_shares, fixed.own), pick(others_src, others, fixed.others)], -1
        )

    # --- decision ----------------------------------------------------------------------
    def decide(
        self,
        features: torch.Tensor,
        prediction: torch.Tensor,
        own_shares: torch.Tensor,
        mate_prediction: torch.Tensor,
        link: torch.Tensor,
        fixed: FixedNeeds | None = None,
    ) -> tuple[Normal, torch.Tensor, torch.Tensor]:
        """Policy over the 2-D action, value ``[B]`` and the aligned prediction ``[B, 3]``.

        ``mate_prediction [B, 3]`` is the teammate's prediction of this step (zeros when
        unlinked or for the target); ``link [B, 1]`` the comm flag.
        """
        x, aligned = self.decision_input(
            features, prediction, own_shares, mate_prediction, link, fixed
        )
        return self.policy(x), self.value(x), aligned

    def decision_input(
        self,
        features: torch.Tensor,
        prediction: torch.Tensor,
        own_shares: torch.Tensor,
        mate_prediction: torch.Tensor,
        link: torch.Tensor,
        fixed: FixedNeeds | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """What actor and critic read, ``[B, D + 6]``, and the aligned prediction ``[B, 3]``."""
        aligned = self.align(prediction, mate_prediction, link)
        return torch.cat([features, self.needs_inputs(own_shares, aligned, fixed)], dim=-1), aligned

    def policy(self, x: torch.Tensor) -> Normal:
        """The Gaussian policy over the 2-D action for decision inputs ``x``."""
        mean = self.actor(x)
        if self.config.actor_mean == "tanh":
            mean = torch.tanh(mean)
        kind = ClippedNormal if self.config.action_log_prob == "clipped" else Normal
        return kind(mean, self.log_std.exp().expand_as(mean), validate_args=False)

    def value(self, x: torch.Tensor) -> torch.Tensor:
        """The critic's value ``[B]`` for decision inputs ``x``."""
        return self.critic(x).squeeze(-1)

    def parameter_groups(self, actor_lr: float, critic_lr: float) -> list[dict]:
        """Adam groups: the critic head at ``critic_lr``, everything else at ``actor_lr``.

        "Everything else" includes the encoder that actor and critic share: the paper gives
        one rate per network, and the encoder learns at the actor's.
        """
        critic = list(self.critic.parameters())
        ids = {id(p) for p in critic}
        rest = [p for p in self.parameters() if id(p) not in ids]
        return [{"params": rest, "lr": actor_lr}, {"params": critic, "lr": critic_lr}]
