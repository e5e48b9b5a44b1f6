"""Configuration of a training run: environment, agents and independent PPO (Eqs. 8-10)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from needsrl.agents.config import AgentConfig
from needsrl.configs import check, check_finite
from needsrl.env.vector import MAX_WORLDS_PER_PROCESS
from needsrl.policies import POLICIES, TARGET_POLICIES, TEAM_POLICIES
from needsrl.world.config import TARGET, UAV, UGV, EnvConfig

MAX_TRAIN_WORLDS = MAX_WORLDS_PER_PROCESS - 10
"""Most training worlds of one run: the process's Bullet clients, less the validation
worlds that pick best.pt."""
MAX_TORCH_THREADS = 64
"""Upper bound of torch_threads (the trainer uses at most the machine's cores)."""
RESUMABLE = ("total_env_steps", "max_minutes", "checkpoint_every", "env_workers")
"""Fields a resumed run may change (its budget, and where its worlds run, which changes no
result); any other difference from the saved config is refused."""


@dataclass(frozen=True)
class TrainConfig:
    """A run: one PPO learner per robot; saved as config.yaml in the run folder."""

    env: EnvConfig = field(default_factory=EnvConfig)
    """The tracking world."""
    team_agent: AgentConfig = field(default_factory=AgentConfig)
    """The networks of UAV and UGV (each its own copy); the ablations of Figs. 3-4 set this one."""
    target_agent: AgentConfig = field(default_factory=AgentConfig)
    """The target's network: its full model (all needs) by default, whatever the team's ablation."""
    target: str = "learn"
    """The target: learn (its own PPO, Eq. 7, the paper's setting), frozen (a checkpoint's), or a scripted policy name."""
    target_checkpoint: str | None = None
    """Run folder or checkpoint file whose target network plays when target is frozen."""
    sparring_fraction: float = 0.25
    """With target learn: the fraction of worlds where the scripted sparring_policy drives the target instead (at least one world is left to the learning target); the team trains in all worlds, the target only in its own. Blind to the UAV overhead, the learning target stays passive for long, and a team that only meets it never learns to pursue (BENCHMARKS.md); 0 is pure self-play."""
    sparring_policy: str = "evasive"
    """The scripted target of the sparring worlds (a policy name)."""
    target_sparring_fraction: float = 0.0
    """With target learn: the fraction of worlds where the scripted target_sparring_policy drives UAV and UGV instead (the mirror of sparring_fraction); the target trains in them, the team does not. Off by default: at 0.25 against intercept the learned target learned intercept's weakness and evaded the held-out greedy_pursuit worse than without (BENCHMARKS.md, issue 9)."""
    pool_fraction: float = 0.0
    """Fictitious self-play (training/pool.py): with target learn, this fraction of worlds plays the learning team against a frozen past target, and as many the learning target against a frozen past team; 0: off."""
    pool_every: int = 10
    """With pool_fraction: add a snapshot of all networks to the pool every this many updates (the initial networks are the first)."""
    pool_size: int = 10
    """With pool_fraction: the newest this many snapshots are kept; each side draws one per update, uniformly."""
    target_sparring_policy: str = "intercept"
    """The scripted team of the target's sparring worlds (a team policy name); not greedy_pursuit, the team that scores the learned target (BENCHMARKS.md), so that the score is on an opponent it never trained against."""
    seed: int = 0
    """Seed of networks, action sampling and the training worlds (world i gets seed + i)."""
    num_envs: int = 32
    """Worlds stepped together (in-process vector env)."""
    rollout_steps: int = 100
    """Decision steps per world per update; a multiple of env.max_steps, so updates end at episode boundaries."""
    seq_len: int = 20
    """Length of the training sequences of the recurrent PPO; divides rollout_steps."""
    total_env_steps: int = 1_000_000
    """Stop after this many env-steps (one env-step moves every robot of one world once)."""
    max_minutes: float | None = None
    """Also stop (at an update boundary) after this many minutes of wall time."""
    actor_lr: float = 1e-3
    """Adam learning rate of everything but the critic head (the paper's actor rate)."""
    critic_lr: float = 1e-4
    """Adam learning rate of the critic head (the paper's). Before the encoder's features were normalised it left the critic at the mean return; now explained variance passes 0.7 within 50k env-steps (BENCHMARKS.md)."""
    gamma: float = 0.9
    """Discount factor (the paper's value)."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_eps: float = 0.2
    """PPO clip range epsilon (Eq. 9; the paper's value)."""
    epochs: int = 3
    """PPO epochs per update."""
    minibatches: int = 4
    """Minibatches per epoch (each made of whole sequences)."""
    target_kl: float | None = None
    """Stop a robot's epochs early once an epoch's mean approximate KL from the rollout's policy passes this (CleanRL's ``target_kl`` tests the last minibatch instead); None: every epoch runs, as the paper's PPO."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient of every trained robot (the target's too, unless target_ent_coef is set)."""
    target_ent_coef: float | None = None
    """The learning target's own entropy bonus coefficient (target learn only); None: ent_coef. With ent_coef 0.01 for all, the learned targets evaded least of the configs tried (BENCHMARKS.md, issue 9)."""
    target_lr_scale: float = 1.0
    """The learning target's learning rates as a multiple of actor_lr and critic_lr (target learn only): below 1 the target learns more slowly than the team (two-timescale self-play)."""
    vf_coef: float = 0.5
    """Value loss coefficient."""
    needs_coef: float = 1.0
    """Coefficient of the needs loss L^N in L = L^N + L^P (Eq. 10)."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip per robot."""
    norm_adv: bool = True
    """Normalise advantages per robot and minibatch."""
    torch_threads: int = 2
    """torch.set_num_threads for the run."""
    parallel_updates: bool = True
    """Run the robots' PPO updates side by side, ``torch_threads`` at a time with one torch
    thread each (the small networks use one thread each better than two threads together)."""
    env_workers: int = 0
    """Subprocesses holding the training worlds (0: this process). Results are the same bit for bit; on 2 cores the pipes cost more than the split gains (0.84x: BENCHMARKS.md, "Training worlds in subprocesses")."""
    checkpoint_every: int = 10
    """Write a checkpoint every this many updates (and at the end)."""
    select_every: int = 10
    """Every this many updates, score the team (mean actions) on held-out validation worlds and keep best.pt where that score peaks (0: off)."""
    select_episodes: int = 20
    """Validation episodes per selection (seeds from 2,000,000: neither training nor evaluation seeds)."""
    select_target: str = "to_destination"
    """The scripted target of the validation episodes; not evasive, the opponent of the reported evaluation, so that the selection is not tuned to it."""

    RENAMED_FIELDS: ClassVar[dict[str, str]] = {
        "best_window": "replaced in needsrl 0.2 by select_every, select_episodes and "
        "select_target: best.pt is now chosen on held-out validation worlds against a "
        "scripted target other than the evaluation's",
        "agent": "split into team_agent (UAV and UGV: the ablations) and target_agent (the "
        "target, its full model by default) in needsrl 0.2, so that an ablation changes the "
        "team alone; write team_agent.FIELD (or target_agent.FIELD). A run folder of needsrl "
        "0.1 cannot be loaded: its networks read fewer inputs; train it again",
    }
    """Fields of earlier versions, with what replaced them (refused by name on load)."""

    def __post_init__(self) -> None:
        check_finite(self)
        allowed = ("learn", "frozen", *sorted(POLICIES))
        check(self.target in allowed, "target", f"one of {allowed}", self.target)
        check(
            (self.target == "frozen") == (self.target_checkpoint is not None),
            "target_checkpoint",
            "a run folder or checkpoint file when target is frozen, else null",
            self.target_checkpoint,
        )
        # One switch decides who drives the target: the run's target field.
        check(
            self.env.target_policy is None,
            "env.target_policy",
            f"null in a training run: the run's target field ({self.target!r}) decides who "
            "drives the target (e.g. target=evasive)",
            self.env.target_policy,
        )
        check(
            isinstance(self.seed, int) and self.seed >= 0,
            "seed",
            "an integer >= 0 (NumPy seeds are non-negative)",
            self.seed,
        )
        check(
            isinstance(self.num_envs, int) and 1 <= self.num_envs <= MAX_TRAIN_WORLDS,
            "num_envs",
            f"an integer from 1 to {MAX_TRAIN_WORLDS} (each world holds its own Bullet client)",
            self.num_envs,
        )
        check(
            isinstance(self.env_workers, int) and 0 <= self.env_workers <= self.num_envs,
            "env_workers",
            f"an integer from 0 (in-process) to num_envs ({self.num_envs})",
            self.env_workers,
        )
        check(
            isinstance(self.torch_threads, int) and 1 <= self.torch_threads <= MAX_TORCH_THREADS,
            "torch_threads",
            f"an integer from 1 to {MAX_TORCH_THREADS}",
            self.torch_threads,
        )
        check(
            self.sparring_policy in POLICIES,
            "sparring_policy",
            f"one of {sorted(POLICIES)}",
            self.sparring_policy,
        )
        check(
            0 <= self.sparring_fraction < 1,
            "sparring_fraction",
            "0 <= fraction < 1 (the learning target needs worlds of its own)",
            self.sparring_fraction,
        )
        check(
            self.target_sparring_policy in TEAM_POLICIES,
            "target_sparring_policy",
            f"a scripted team policy, one of {TEAM_POLICIES}",
            self.target_sparring_policy,
        )
        check(
            0 <= self.target_sparring_fraction < 1,
            "target_sparring_fraction",
            "0 <= fraction < 1 (the learning team needs worlds of its own)",
            self.target_sparring_fraction,
        )
        check(
            0 <= self.pool_fraction < 0.5,
            "pool_fraction",
            "0 <= fraction < 0.5 (it is taken twice: past targets, past teams)",
            self.pool_fraction,
        )
        for f in ("pool_every", "pool_size"):
            v = getattr(self, f)
            check(isinstance(v, int) and v >= 1, f, "an integer >= 1", v)
        taken = self.sparring_fraction + self.target_sparring_fraction + 2 * self.pool_fraction
        check(
            taken <= 1,
            "target_sparring_fraction",
            f"sparring_fraction + target_sparring_fraction + 2 * pool_fraction at most 1 "
            f"(a world has one non-learning side at most); got {taken:g}",
            self.target_sparring_fraction,
        )
        for f in (
            "num_envs",
            "rollout_steps",
            "seq_len",
            "total_env_steps",
            "epochs",
            "minibatches",
        ):
            v = getattr(self, f)
            check(isinstance(v, int) and v >= 1, f, "an integer >= 1", v)
        check(
            self.rollout_steps % self.env.max_steps == 0,
            "rollout_steps",
            f"a multiple of env.max_steps ({self.env.max_steps}) so that checkpoints fall on "
            "episode boundaries",
            self.rollout_steps,
        )
        check(
            self.rollout_steps % self.seq_len == 0,
            "seq_len",
            f"a divisor of rollout_steps ({self.rollout_steps})",
            self.seq_len,
        )
        sequences = self.num_envs * self.rollout_steps // self.seq_len
        check(
            self.minibatches <= sequences,
            "minibatches",
            f"at most the number of sequences per update ({sequences})",
            self.minibatches,
        )
        for f in ("actor_lr", "critic_lr", "clip_eps", "max_grad_norm"):
            v = getattr(self, f)
            check(v > 0, f, "a number > 0", v)
        check(
            self.target_kl is None or self.target_kl > 0,
            "target_kl",
            "null or a number > 0",
            self.target_kl,
        )
        check(0 < self.gamma <= 1, "gamma", "0 < gamma <= 1", self.gamma)
        check(0 <= self.gae_lambda <= 1, "gae_lambda", "0 <= lambda <= 1", self.gae_lambda)
        for f in ("ent_coef", "vf_coef", "needs_coef"):
            v = getattr(self, f)
            check(v >= 0, f, "a number >= 0", v)
        check(
            self.target_ent_coef is None or self.target_ent_coef >= 0,
            "target_ent_coef",
            "null or a number >= 0",
            self.target_ent_coef,
        )
        check(
            self.target_ent_coef is None or self.target == "learn",
            "target_ent_coef",
            "null unless target is learn (a frozen or scripted target is not trained)",
            self.target_ent_coef,
        )
        check(self.target_lr_scale > 0, "target_lr_scale", "a number > 0", self.target_lr_scale)
        check(
            self.target_lr_scale == 1.0 or self.target == "learn",
            "target_lr_scale",
            "1.0 unless target is learn (a frozen or scripted target is not trained)",
            self.target_lr_scale,
        )
        check(
            isinstance(self.select_every, int) and self.select_every >= 0,
            "select_every",
            "an integer >= 0",
            self.select_every,
        )
        check(
            isinstance(self.select_episodes, int) and self.select_episodes >= 1,
            "select_episodes",
            "an integer >= 1",
            self.select_episodes,
        )
        check(
            self.select_target in TARGET_POLICIES,
            "select_target",
            f"a scripted target policy, one of {TARGET_POLICIES}",
            self.select_target,
        )
        check(
            self.checkpoint_every >= 1, "checkpoint_every", "an integer >= 1", self.checkpoint_every
        )
        check(
            self.max_minutes is None or self.max_minutes > 0,
            "max_minutes",
            "null or a number > 0",
            self.max_minutes,
        )

    def agent_configs(self) -> dict[str, AgentConfig]:
        """Each robot's AgentConfig by agent id: the team's for UAV and UGV, the target's."""
        return {UAV: self.team_agent, UGV: self.team_agent, TARGET: self.target_agent}

    def ent_coef_of(self, agent: str) -> float:
        """The entropy bonus coefficient of one robot's PPO loss (target_ent_coef for the target when set)."""
        if agent == TARGET and self.target_ent_coef is not None:
            return self.target_ent_coef
        return self.ent_coef

    def lrs_of(self, agent: str) -> tuple[float, float]:
        """One robot's (actor, critic) learning rates: the target's scaled by target_lr_scale."""
        scale = self.target_lr_scale if agent == TARGET else 1.0
        return self.actor_lr * scale, self.critic_lr * scale

    @property
    def sparring_worlds(self) -> int:
        """Worlds with the scripted sparring target: 0 unless the target learns."""
        if self.target != "learn":
            return 0
        return min(round(self.sparring_fraction * self.num_envs), self.num_envs - 1)

    @property
    def target_sparring_worlds(self) -> int:
        """Worlds with the scripted sparring team: 0 unless the target learns; the team
        keeps at least one world (and the sparring worlds above, which are its too)."""
        if self.target != "learn":
            return 0
        n = self.num_envs
        return min(round(self.target_sparring_fraction * n), n - max(self.sparring_worlds, 1))

    @property
    def pool_worlds(self) -> int:
        """Worlds with a past target, and as many with a past team: 0 unless the target
        learns; each side keeps at least one world of its own."""
        if self.target != "learn":
            return 0
        n, taken = self.num_envs, self.sparring_worlds + self.target_sparring_worlds
        return max(min(round(self.pool_fraction * n), (n - taken - 1) // 2), 0)

    @property
    def env_steps_per_update(self) -> int:
        return self.num_envs * self.rollout_steps
