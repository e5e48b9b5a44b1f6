"""The paper's per-robot network under RLlib: an RLModule, its L^N loss, and a PPO config.

Each robot is its own module of a ``MultiRLModule`` (module id = agent id), so no parameters
are shared between robots and every robot is trained by its own PPO loss, as in needsrl's
trainer (Eqs. 8-10). The module is :class:`~needsrl.agents.networks.RobotNetwork` itself:
the CNN over the map, the encoder MLP and LSTM, the chained need predictors, the Needs
Alignment net, actor and critic.

What RLlib cannot express, and what is done instead:

- **The same-step exchange of predictions.** needsrl's runtime encodes every robot, then
  swaps the UAV's and UGV's predictions of the target's needs before either decides.
  RLlib runs each module on its own batch, so here the teammate's prediction is zeros and
  the alignment net sees its own prediction only (at initialisation it is the identity of
  it). The link flag, the teammate's needs, pose and map still arrive through the ``comm``
  and ``comm_map`` observations.
- **L^N (Eq. 8, Huber).** Its label, the other side's true need shares, is
  ``infos["train_label_other_shares"]``. :class:`AddNeedsLabels` (a learner connector)
  copies it into the train batch and :class:`NeedsPPOLearner` adds
  ``needs_coef * huber(aligned, label)`` to RLlib's PPO loss for robots whose needs mode
  trains the predictor.

RLlib cuts episodes into sequences of ``max_seq_len`` steps that never cross an episode
end, so the LSTM's state needs no reset flags inside a sequence.

Use: ``algo = ppo_config(EnvConfig(max_steps=100)).build_algo(); algo.train()`` (the
``ray`` extra: ``pip install -e ".[ray]"``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

import needsrl
from needsrl.agents.config import AgentConfig
from needsrl.agents.networks import RobotNetwork
from needsrl.configs import InputError, from_dict, to_dict
from needsrl.env.spaces import observation_spaces
from needsrl.world.config import TEAM, EnvConfig

ENV_NAME = "needsrl-tracking"
"""The name the tracking world is registered under with RLlib (``config.environment``)."""
NEEDS_LABELS = "needs_labels"
"""Train-batch column of L^N's label: the other side's true need shares ``[..., 3]``."""
NEEDS_ALIGNED = "needs_aligned"
"""forward_train output: the aligned prediction that the decision module saw ``[..., 3]``."""


def make_rllib_env(env_config: dict[str, Any]) -> ParallelPettingZooEnv:
    """RLlib's env creator: ``env_config`` holds ``needsrl.make_env`` overrides (dotted
    names allowed) and, optionally, ``target_policy`` (a scripted target: the team alone
    learns)."""
    overrides = dict(env_config)
    target_policy = overrides.pop("target_policy", None)
    return ParallelPettingZooEnv(needsrl.make_env(target_policy=target_policy, **overrides))


register_env(ENV_NAME, make_rllib_env)


def _check_under_rllib(name: str, agent: AgentConfig) -> None:
    """Refuse what RLlib cannot train: it scores actions with its own diagonal Gaussian."""
    if agent.action_log_prob != "density":
        raise InputError(
            f"{name}.action_log_prob: got {agent.action_log_prob!r}; allowed under RLlib: "
            "'density' (RLlib's diagonal Gaussian scores the actions)"
        )


class NeedsRLModule(TorchRLModule, ValueFunctionAPI):
    """One robot's :class:`RobotNetwork` as a stateful RLModule (LSTM ``h``, ``c``).

    ``model_config``: ``agent`` (an :class:`AgentConfig` as a dict), ``team`` (bool: UAV or
    UGV) and RLlib's ``max_seq_len``. Batches arrive ``[B, T, ...]``; the action
    distribution's inputs are the policy's mean (tanh-bounded or linear, as the agent's
    ``actor_mean``) and its log-std (RLlib's diagonal Gaussian); the critic reads the same
    decision input as the actor.
    """

    def setup(self) -> None:
        cfg = self.model_config
        self.agent_config = from_dict(AgentConfig, dict(cfg.get("agent", {})), "agent.")
        _check_under_rllib("agent", self.agent_config)
        self.net = RobotNetwork(self.observation_space, self.agent_config, bool(cfg["team"]))

    def get_initial_state(self) -> dict[str, np.ndarray]:
        d = self.agent_config.feature_dim
        return {"h": np.zeros(d, np.float32), "c": np.zeros(d, np.float32)}

    def _decision(self, batch: dict[str, Any]) -> dict[str, torch.Tensor]:
        """The encoder over ``T`` steps, then the decision module, for ``B`` sequences."""
        obs = batch[Columns.OBS]
        b, t = obs["vector"].shape[:2]
        flat = {k: v.reshape(b * t, *v.shape[2:]) for k, v in obs.items()}
        x = self.net.embed(flat).reshape(b, t, -1)
        state = (batch[Columns.STATE_IN]["h"], batch[Columns.STATE_IN]["c"])
        no_starts = torch.zeros(b)  # sequences never cross an episode end
        hs = []
        for step in range(t):
            state = self.net.recur(x[:, step], state, no_starts)
            hs.append(state[0])
        features = self.net.features(torch.stack(hs, dim=1).reshape(b * t, -1))
        prediction = self.net.predict_needs(features)
        link = flat["comm"][:, :1] if "comm" in flat else torch.zeros(b * t, 1)
        decision_input, aligned = self.net.decision_input(
            features,
            prediction,
            flat["own_needs"][:, 3:6],
            torch.zeros_like(prediction),  # no same-step exchange under RLlib (module doc)
            link,
        )
        policy = self.net.policy(decision_input)
        dist_inputs = torch.cat([policy.mean, policy.stddev.log()], dim=-1)
        return {
            Columns.ACTION_DIST_INPUTS: dist_inputs.reshape(b, t, -1),
            Columns.STATE_OUT: {"h": state[0], "c": state[1]},
            Columns.EMBEDDINGS: decision_input.reshape(b, t, -1),
            NEEDS_ALIGNED: aligned.reshape(b, t, 3),
        }

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        out = self._decision(batch)
        return {k: out[k] for k in (Columns.ACTION_DIST_INPUTS, Columns.STATE_OUT)}

    def _forward_train(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        return self._decision(batch)

    def compute_values(
        self, batch: dict[str, Any], embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        if embeddings is None:
            embeddings = self._decision(batch)[Columns.EMBEDDINGS]
        return self.net.value(embeddings)


class AddNeedsLabels(ConnectorV2):
    """Learner connector: L^N's label (``infos["train_label_other_shares"]``) per step.

    An episode's infos line up with its observations (the first from ``reset``), so each
    step's label is the one returned with the observation the robot decided on.
    """

    def __call__(
        self,
        *,
        rl_module: Any,
        batch: dict[str, Any],
        episodes: list[Any],
        explore: bool | None = None,
        shared_data: dict | None = None,
        **kwargs: Any,
    ) -> Any:
        for episode in self.single_agent_episode_iterator(episodes, agents_that_stepped_only=False):
            infos = episode.get_infos(slice(0, len(episode)))
            labels = [np.asarray(i["train_label_other_shares"], np.float32) for i in infos]
            self.add_n_batch_items(
                batch,
                NEEDS_LABELS,
                items_to_add=labels,
                num_items=len(episode),
                single_agent_episode=episode,
            )
        return batch


class NeedsPPOLearner(PPOTorchLearner):
    """RLlib's PPO loss plus ``needs_coef * L^N`` (Eq. 8) for robots that train predictors.

    ``needs_coef`` comes from ``config.learner_config_dict`` (default 1.0, needsrl's).
    """

    def compute_loss_for_module(
        self, *, module_id: str, config: Any, batch: dict[str, Any], fwd_out: dict[str, Any]
    ) -> torch.Tensor:
        loss = super().compute_loss_for_module(
            module_id=module_id, config=config, batch=batch, fwd_out=fwd_out
        )
        module = self.module[module_id].unwrapped()
        if not module.agent_config.trains_predictor:
            return loss
        delta = module.agent_config.huber_delta
        per_step = F.huber_loss(
            fwd_out[NEEDS_ALIGNED], batch[NEEDS_LABELS], delta=delta, reduction="none"
        ).mean(-1)
        if Columns.LOSS_MASK in batch:
            mask = batch[Columns.LOSS_MASK]
            needs_loss = per_step[mask].sum() / mask.sum().clamp(min=1)
        else:
            needs_loss = per_step.mean()
        self.metrics.log_value((module_id, "needs_loss"), needs_loss.item(), window=1)
        coef = float(config.learner_config_dict.get("needs_coef", 1.0))
        return loss + coef * needs_loss


def ppo_config(
    env: EnvConfig | None = None,
    *,
    team_agent: AgentConfig | None = None,
    target_agent: AgentConfig | None = None,
    target_policy: str | None = None,
    max_seq_len: int = 20,
    needs_coef: float = 1.0,
) -> PPOConfig:
    """RLlib's PPO (new API stack) training every robot's needsrl network on ``env``.

    ``target_policy`` (a scripted target's name) leaves the team as the only learners;
    without it the target learns too (the paper's setting). Set RLlib's own batch sizes,
    learning rates and env runners on the returned config as usual.
    """
    env = env or EnvConfig()
    if not isinstance(max_seq_len, int) or max_seq_len < 1:
        raise InputError(f"max_seq_len: got {max_seq_len!r}; allowed: an integer >= 1")
    if not isinstance(needs_coef, (int, float)) or not 0 <= needs_coef < float("inf"):
        raise InputError(f"needs_coef: got {needs_coef!r}; allowed: a finite number >= 0")
    env_overrides = to_dict(env)
    if target_policy is not None:
        env_overrides["target_policy"] = target_policy
    configs = {True: team_agent or AgentConfig(), False: target_agent or AgentConfig()}
    _check_under_rllib("team_agent", configs[True])
    _check_under_rllib("target_agent", configs[False])
    probe = needsrl.make_env(env, target_policy=target_policy)
    agents = list(probe.possible_agents)
    spaces = observation_spaces(env, agents)
    specs = {
        a: RLModuleSpec(
            module_class=NeedsRLModule,
            observation_space=spaces[a],
            action_space=probe.action_space(a),
            model_config={
                "agent": to_dict(configs[a in TEAM]),
                "team": a in TEAM,
                "max_seq_len": max_seq_len,
            },
        )
        for a in agents
    }
    probe.close()
    return (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_overrides)
        .multi_agent(policies=set(agents), policy_mapping_fn=lambda agent_id, *a, **k: agent_id)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs=specs))
        .training(learner_class=NeedsPPOLearner)
        .learners(
            learner_connector=lambda *spaces_: AddNeedsLabels(),
            learner_config_dict={"needs_coef": needs_coef},
        )
    )


__all__ = [
    "ENV_NAME",
    "AddNeedsLabels",
    "NeedsPPOLearner",
    "NeedsRLModule",
    "make_rllib_env",
    "ppo_config",
]
