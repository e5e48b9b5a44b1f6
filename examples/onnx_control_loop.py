"""Run an exported team in the tracking world without torch: onnxruntime and NumPy only.

    needsrl export runs/NAME --out exported/NAME
    python examples/onnx_control_loop.py exported/NAME

The world here is needsrl's simulator; on a robot, ``obs`` would come from its sensors in
the same layout (``manifest.json`` lists each input's shape and dtype).
"""

from __future__ import annotations

import sys

import numpy as np

from needsrl.configs import from_dict
from needsrl.deploy.onnx_team import OnnxTeam
from needsrl.env.tracking import TrackingEnv
from needsrl.world.config import EnvConfig


def main(folder: str, episodes: int = 1) -> float:
    team = OnnxTeam(folder)
    # The world the run trained in (a learned target is one of the exported robots).
    env = TrackingEnv(from_dict(EnvConfig, team.manifest["env"]))
    total = 0.0
    for episode in range(episodes):
        obs, _ = env.reset(seed=1_000_000 + episode)
        team.reset(num_envs=1)
        while env.agents:
            batched = {a: {k: v[None] for k, v in o.items()} for a, o in obs.items()}
            decisions = team.step(batched)  # the same-step exchange happens inside
            actions = {a: decisions[a]["action"][0] for a in env.agents}
            obs, rewards, _, _, _ = env.step(actions)
            total += rewards["uav_0"] + rewards["ugv_0"]
    env.close()
    return total / episodes


if __name__ == "__main__":
    team_return = main(sys.argv[1])
    print(f"team return per episode: {team_return:.1f}; torch loaded: {'torch' in sys.modules}")
    np.testing.assert_equal("torch" in sys.modules, False)
