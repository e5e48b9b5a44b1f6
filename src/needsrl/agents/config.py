"""Configuration of one robot's needs-guided network (paper: "Network Architecture")."""

from __future__ import annotations

from dataclasses import dataclass

from needsrl.configs import check, check_finite

NEEDS_MODES = ("all", "own", "others", "none", "fixed_own", "fixed_others")
ACTOR_MEANS = ("tanh", "linear")
ACTION_LOG_PROBS = ("density", "clipped")
LEARNING_ONLY = ("init_log_std", "huber_delta", "detach_needs", "action_log_prob")
"""AgentConfig fields that shape only how a network learns, not what a trained one does:
a frozen network may have been trained with other values."""


@dataclass(frozen=True)
class AgentConfig:
    """Sizes and needs inputs of a robot's network (each robot has its own copy).

    A run has two: ``team_agent`` for UAV and UGV (the paper's ablations change this one)
    and ``target_agent`` for the target (its full model by default).
    """

    needs_mode: str = "all"
    """Needs the decision module sees: all, own, others, none (Fig. 4), fixed_own, fixed_others (Fig. 3)."""
    fixed_shares: tuple[float, float, float] | None = None
    """The constant (E, R, G) share vector that fixed_own / fixed_others put in place of that input."""
    aux_predictor: bool = False
    """Train the need predictor (L^N) even in modes that do not use its prediction (own, none, fixed_others)."""
    cnn_channels: tuple[int, int] = (8, 16)
    """Channels of the encoder's two convolution layers (3x3, stride 2 each)."""
    mlp_hidden: int = 128
    """Width of the first layer of the encoder's 2-layer MLP."""
    feature_dim: int = 64
    """Width of the encoder's output and of its LSTM cell."""
    predictor_hidden: int = 32
    """Hidden width of each need predictor and of the alignment net."""
    decision_hidden: tuple[int, int] = (42, 100)
    """Widths of the actor's and the critic's 2-layer MLPs (the paper's 42 then 100 units)."""
    actor_mean: str = "tanh"
    """The Gaussian policy's mean: tanh (bounded to the action box) or linear (unbounded; the env clips actions, as CleanRL's continuous PPO). A saturated tanh passes no gradient, so a mean pushed to a corner of the box stays there (BENCHMARKS.md, issue 9)."""
    action_log_prob: str = "density"
    """How PPO scores a sampled action: density (the Gaussian density at the sample, which the env then clips to the box) or clipped (the probability of the action the env executes: for a sample beyond a bound, the Gaussian's mass beyond it; clipped-action policy gradient, Fujita & Maeda 2018), which removes the push of clipped samples on the mean toward and past the box's edge."""
    init_log_std: float = -0.5
    """Initial log standard deviation of the Gaussian policy."""
    huber_delta: float = 1.5
    """delta of the needs loss L^N (Eq. 8; the paper's value)."""
    detach_needs: bool = True
    """Stop the policy gradient at the predicted needs: predictors learn from L^N alone."""

    def __post_init__(self) -> None:
        check_finite(self, "")
        check(
            self.needs_mode in NEEDS_MODES,
            "needs_mode",
            f"one of {NEEDS_MODES}",
            self.needs_mode,
        )
        check(
            self.actor_mean in ACTOR_MEANS, "actor_mean", f"one of {ACTOR_MEANS}", self.actor_mean
        )
        check(
            self.action_log_prob in ACTION_LOG_PROBS,
            "action_log_prob",
            f"one of {ACTION_LOG_PROBS}",
            self.action_log_prob,
        )
        fixed = self.needs_mode.startswith("fixed_")
        if fixed:
            s = self.fixed_shares
            ok = (
                s is not None
                and len(s) == 3
                and all(x >= 0 for x in s)
                and abs(sum(s) - 1.0) < 1e-6
            )
            check(ok, "fixed_shares", "three shares >= 0 summing to 1 (E, R, G)", s)
        else:
            check(
                self.fixed_shares is None,
                "fixed_shares",
                "null unless needs_mode is fixed_own or fixed_others",
                self.fixed_shares,
            )
        for f in ("mlp_hidden", "feature_dim", "predictor_hidden"):
            v = getattr(self, f)
            check(isinstance(v, int) and v >= 1, f, "an integer >= 1", v)
        for f in ("cnn_channels", "decision_hidden"):
            v = getattr(self, f)
            check(all(isinstance(x, int) and x >= 1 for x in v), f, "integers >= 1", v)
        check(self.huber_delta > 0, "huber_delta", "a number > 0", self.huber_delta)

    @property
    def reads_own_needs(self) -> bool:
        """The encoder reads the robot's raw needs and, over the link, its teammate's needs.

        Off in ``others`` and ``none``: those ablations see no needs of their own side at
        all. The ``fixed_*`` modes read them like ``all``: they replace one shares input of
        the decision module, nothing else (Fig. 3).
        """
        return self.needs_mode not in ("others", "none")

    @property
    def uses_own(self) -> bool:
        """The decision module sees the robot's own (live) need shares."""
        return self.needs_mode in ("all", "own", "fixed_others")

    @property
    def uses_others(self) -> bool:
        """The decision module sees the (aligned) prediction of the others' needs."""
        return self.needs_mode in ("all", "others", "fixed_own")

    @property
    def trains_predictor(self) -> bool:
        """Whether the need predictor (and the alignment net) are trained with L^N."""
        return self.uses_others or self.aux_predictor


def needs_sources(
    config: AgentConfig, fix_own: bool = False, fix_others: bool = False
) -> tuple[str, str]:
    """Where the decision module's two needs inputs come from: ``live``, ``fixed`` or ``zero``.

    The first is the robot's own shares, the second the (aligned) prediction of the other
    side's. One switch for the torch and the NumPy paths. ``fix_own`` / ``fix_others`` are
    evaluation-time interventions on a trained network (Fig. 3: a share vector fixed in
    the decision input while the true needs keep changing); the ``fixed_*`` modes are the
    same intervention applied during training.
    """
    mode = config.needs_mode
    if fix_own or mode == "fixed_own":
        own = "fixed"
    else:
        own = "live" if config.uses_own else "zero"
    if fix_others or mode == "fixed_others":
        others = "fixed"
    else:
        others = "live" if config.uses_others else "zero"
    return own, others
