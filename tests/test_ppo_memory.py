"""Recurrent PPO end to end on a memory task: only an LSTM that keeps the cue can solve it."""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces

from needsrl import EnvConfig
from needsrl.training.config import TrainConfig
from needsrl.training.trainer import Trainer


class CueEnv:
    """A memory task with VectorTrackingEnv's interface: a cue (+1 or -1) is shown only at
    the first of ``length`` steps; the last step pays +1 when the action's x has the cue's
    sign, -1 otherwise. Without memory the best success rate is 0.5."""

    possible_agents = ["target_0"]

    def __init__(self, n: int, length: int = 5) -> None:
        self.num_envs, self.length = n, length
        self.space = spaces.Dict(
            {
                "map": spaces.Box(0, 1, (6, 4, 4), np.uint8),
                "vector": spaces.Box(-1, 1, (2,), np.float32),
                "own_needs": spaces.Box(-1, 1, (6,), np.float32),
            }
        )
        self.rng = np.random.default_rng(0)

    def observation_space(self, agent):
        return self.space

    def _obs(self):
        vec = np.zeros((self.num_envs, 2), np.float32)
        vec[:, 0] = self.cue * (self.t == 0)
        vec[:, 1] = self.t / self.length
        n = self.num_envs
        obs = {
            "map": np.zeros((n, 6, 4, 4), np.uint8),
            "vector": vec,
            "own_needs": np.zeros((n, 6), np.float32),
        }
        return {"target_0": obs}, {"target_0": {"train_label_other_shares": np.full((n, 3), 1 / 3)}}

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)
        self.t = 0
        self.cue = self.rng.choice([-1.0, 1.0], self.num_envs)
        return self._obs()

    def episode_starts(self):
        return [None] * self.num_envs

    def step(self, actions):
        self.t += 1
        done = self.t == self.length
        x = actions["target_0"][:, 0]
        reward = np.where(np.sign(x) == self.cue, 1.0, -1.0) if done else np.zeros(self.num_envs)
        trunc = np.full(self.num_envs, done)
        infos = {}
        if done:
            final_obs, _ = self._obs()
            infos["final_observation"] = final_obs
            infos["final_info"] = {
                "target_0": {"success": reward > 0, "tracked_fraction": (reward > 0).astype(float)}
            }
            self.t = 0
            self.cue = self.rng.choice([-1.0, 1.0], self.num_envs)
        obs, info = self._obs()
        infos.update(info)
        return (
            obs,
            {"target_0": reward},
            {"target_0": np.zeros(self.num_envs, bool)},
            {"target_0": trunc},
            infos,
        )

    def close(self):
        pass


def test_recurrent_path_solves_a_memory_task(tmp_path):
    torch.set_num_threads(1)
    env_cfg = EnvConfig(max_steps=5)
    cfg = TrainConfig(
        env=env_cfg,
        num_envs=16,
        rollout_steps=20,
        seq_len=5,
        minibatches=4,
        epochs=4,
        total_env_steps=16 * 20 * 60,
        gamma=0.99,
        critic_lr=1e-3,
        torch_threads=1,
        seed=1,
        sparring_fraction=0.0,  # no tracking world to spar in
        target_sparring_fraction=0.0,
    )
    trainer = Trainer(cfg, tmp_path, env=CueEnv(16))
    history = trainer.run(progress=False)
    trainer.close()
    late = np.mean([h["charts/success_rate"] for h in history[-5:]])
    print("memory task success over the last 5 updates:", late)
    assert late >= 0.9
