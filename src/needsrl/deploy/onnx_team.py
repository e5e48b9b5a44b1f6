"""Run exported robots without torch: onnxruntime and NumPy only.

``OnnxTeam(folder)`` loads what ``needsrl export`` wrote and steps every robot of one
or more worlds as the trainer does: each robot encodes, UAV and UGV swap their
predictions (only while linked), then each decides; the mean action is returned. It keeps
the LSTM states between calls; ``reset()`` starts new episodes. This module imports
neither torch nor the rest of needsrl, so a robot's computer needs only ``numpy`` and
``onnxruntime`` (``pip install -e ".[onnx]"`` here).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

MATES = {"uav_0": "ugv_0", "ugv_0": "uav_0"}


class OnnxTeam:
    """The exported robots of one run, stepped together (batch of ``N`` worlds)."""

    def __init__(self, folder: str | Path, agents: list[str] | None = None) -> None:
        import onnxruntime as ort  # the optional extra, needed only here

        folder = Path(folder)
        path = folder / "manifest.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no manifest; write one with `needsrl export`")
        self.manifest = json.loads(path.read_text())
        known = list(self.manifest["agents"])
        self.agents = agents or known
        unknown = [a for a in self.agents if a not in known]
        if unknown:
            raise ValueError(f"agents: {unknown} not exported in {folder}; allowed: {known}")
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1  # batch-1 control: one thread is fastest
        options.inter_op_num_threads = 1

        def session(name: str) -> Any:
            return ort.InferenceSession(
                str(folder / name), options, providers=["CPUExecutionProvider"]
            )

        spec = self.manifest["agents"]
        self.encode = {a: session(spec[a]["encode"]) for a in self.agents}
        self.decide = {a: session(spec[a]["decide"]) for a in self.agents}
        self.keys = {a: sorted(spec[a]["observation"]) for a in self.agents}
        # The exporter drops inputs a graph never reads (the target's decide reads no
        # teammate), so each call feeds what its session declares.
        self.encode_inputs = {a: {i.name for i in e.get_inputs()} for a, e in self.encode.items()}
        self.decide_inputs = {a: {i.name for i in d.get_inputs()} for a, d in self.decide.items()}
        self.states: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.start = np.ones(1, np.float32)

    def reset(self, num_envs: int = 1) -> None:
        """New episodes in ``num_envs`` worlds: zero states at the next step."""
        size = {a: self.manifest["agents"][a]["state_size"] for a in self.agents}
        self.states = {
            a: (np.zeros((num_envs, n), np.float32), np.zeros((num_envs, n), np.float32))
            for a, n in size.items()
        }
        self.start = np.ones(num_envs, np.float32)

    def step(self, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
        """Every robot's decision for observations ``[N, ...]`` per key: ``action``,
        ``value``, ``prediction`` and ``aligned``."""
        if not self.states:
            n = next(iter(next(iter(obs.values())).values())).shape[0]
            self.reset(n)
        encoded = {}
        for a in self.agents:
            feeds = {k: np.ascontiguousarray(obs[a][k]) for k in self.keys[a]}
            h, c = self.states[a]
            feeds.update(h=h, c=c, start=self.start)
            feeds = {k: v for k, v in feeds.items() if k in self.encode_inputs[a]}
            features, h2, c2, prediction = self.encode[a].run(None, feeds)
            encoded[a] = (features, prediction)
            self.states[a] = (h2, c2)
        out = {}
        for a in self.agents:
            features, prediction = encoded[a]
            link = obs[a]["comm"][:, :1] if "comm" in obs[a] else np.zeros_like(prediction[:, :1])
            mate = MATES.get(a)
            if mate in encoded:
                mate_prediction = encoded[mate][1] * link
            else:
                mate_prediction = np.zeros_like(prediction)
            feeds = {
                "features": features,
                "prediction": prediction,
                "own_shares": np.ascontiguousarray(obs[a]["own_needs"][:, 3:6]),
                "mate_prediction": mate_prediction.astype(np.float32),
                "link": link.astype(np.float32),
            }
            names = self.decide_inputs[a]
            action, value, aligned = self.decide[a].run(
                None, {k: v for k, v in feeds.items() if k in names}
            )
            out[a] = {
                "action": action,
                "value": value,
                "prediction": prediction,
                "aligned": aligned,
            }
        self.start = np.zeros_like(self.start)
        return out
