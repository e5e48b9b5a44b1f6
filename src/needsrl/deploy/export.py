"""``needsrl export RUN --out DIR``: each robot's decision network as a pair of ONNX files.

Per robot, ``AGENT_encode.onnx`` and ``AGENT_decide.onnx``, the two halves of one step as
the trainer runs it (``NeedsAgents.act``):

- **encode**: the observation (one input per key, the maps as uint8), the LSTM state
  ``h, c`` and ``start`` (1 at an episode's first step: the state is zeroed) -> the
  features, the new ``h, c`` and the robot's prediction of the other side's need shares;
- **decide**: the features, that prediction, the teammate's prediction of this step (zeros
  when unlinked, and for the target) and the comm ``link`` -> the mean action, the value
  and the aligned prediction.

Between the two, UAV and UGV swap their predictions: that is the same-step exchange, and
it is why a step is two calls (``needsrl.deploy.onnx_team.OnnxTeam`` does it in NumPy).
``manifest.json`` lists the inputs, their order, shapes and dtypes, and the state size.
Interventions (fixed shares) are not exported: the files run the trained model as it is.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

import needsrl
from needsrl.agents.runtime import NeedsAgents, link_of
from needsrl.configs import InputError, to_dict, write_text_atomic
from needsrl.env.spaces import observation_spaces
from needsrl.experiments.evaluate import load_agents, load_run
from needsrl.world.config import ROBOTS

OPSET = 17
MANIFEST = "manifest.json"


class _Encode(nn.Module):
    def __init__(self, net: nn.Module, keys: list[str]) -> None:
        super().__init__()
        self.net, self.keys = net, keys

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        *obs, h, c, start = inputs
        features, (h2, c2), prediction = self.net.encode(
            dict(zip(self.keys, obs, strict=True)), (h, c), start
        )
        return features, h2, c2, prediction


class _Decide(nn.Module):
    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(
        self,
        features: torch.Tensor,
        prediction: torch.Tensor,
        own_shares: torch.Tensor,
        mate_prediction: torch.Tensor,
        link: torch.Tensor,
    ) -> tuple[torch.Tensor, ...]:
        dist, value, aligned = self.net.decide(
            features, prediction, own_shares, mate_prediction, link
        )
        return dist.mean, value, aligned


def _export(
    module: nn.Module, args: tuple, path: Path, names_in: list[str], names_out: list[str]
) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the exporter's notes on tracing fixed shapes
        torch.onnx.export(
            module,
            args,
            str(tmp),
            input_names=names_in,
            output_names=names_out,
            dynamic_axes={n: {0: "batch"} for n in names_in + names_out},
            opset_version=OPSET,
            dynamo=False,
        )
    tmp.replace(path)


def export_networks(team: NeedsAgents, spaces: dict, out: Path) -> dict[str, Any]:
    """Write each of ``team``'s networks as its encode/decide pair into ``out``; returns
    the manifest's per-agent entries."""
    entries: dict[str, Any] = {}
    for a, net in team.networks.items():
        net = net.eval()
        keys = sorted(spaces[a].spaces)
        # One world; the batch axis is dynamic.
        obs = {k: torch.as_tensor(spaces[a][k].sample()[None]) for k in keys}
        h, c = net.initial_state(1)
        start = torch.ones(1)
        with torch.no_grad():
            features, _, prediction = net.encode(obs, (h, c), start)
        _export(
            _Encode(net, keys),
            (*obs.values(), h, c, start),
            out / f"{a}_encode.onnx",
            [*keys, "h", "c", "start"],
            ["features", "h_out", "c_out", "prediction"],
        )
        _export(
            _Decide(net),
            (
                features,
                prediction,
                obs["own_needs"][:, 3:6],
                torch.zeros_like(prediction),
                link_of(obs),
            ),
            out / f"{a}_decide.onnx",
            ["features", "prediction", "own_shares", "mate_prediction", "link"],
            ["action", "value", "aligned"],
        )
        entries[a] = {
            "encode": f"{a}_encode.onnx",
            "decide": f"{a}_decide.onnx",
            "observation": {
                k: {"shape": list(spaces[a][k].shape), "dtype": str(spaces[a][k].dtype)}
                for k in keys
            },
            "state_size": int(h.shape[1]),
            "has_comm": "comm" in keys,
        }
    return entries


def export_run(run: str | Path, out: str | Path, checkpoint: str = "last") -> dict[str, Any]:
    """Write every trained robot's encode/decide pair and the manifest into ``out``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} is a file; allowed: a folder (created if missing)")
    cfg, ckpt = load_run(run, checkpoint)
    agents = [a for a in ROBOTS if a in ckpt["networks"]]
    team = load_agents(cfg, ckpt, agents, run)
    out.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, Any] = {
        "needsrl": needsrl.__version__,
        "run": str(run),
        "checkpoint": checkpoint,
        "update": ckpt["counters"]["update"],
        "opset": OPSET,
        "env": to_dict(cfg.env),  # the world the networks were trained in (EnvConfig)
        "agents": export_networks(team, observation_spaces(cfg.env, agents), out),
    }
    write_text_atomic(out / MANIFEST, json.dumps(manifest, indent=1))
    return manifest
