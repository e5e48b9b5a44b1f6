"""Checkpoints: written atomically, read with ``torch.load(weights_only=True)``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from needsrl.configs import InputError

FORMAT = 3
"""Version of the checkpoint layout; bumped when it changes (2: networks gained a LayerNorm;
3: networks read the teammate's needs and pose, team and target have their own configs)."""
FORMAT_NOTE = "format 3: networks read the teammate's needs and pose; team_agent and target_agent"
KEYS = {
    "networks": ("version", "config", "networks", "counters"),
    "resume": (
        "version", "config", "networks", "counters", "optimizers", "torch_rng", "generator",
        "episode_starts", "best",
    ),
}  # fmt: skip
"""What each use of a checkpoint needs: networks (evaluate, best.pt, a frozen target) or a
whole training state (resume: only checkpoint.pt has one)."""


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` via a temporary file, fsync and rename (never torn)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save({"format": FORMAT, **payload}, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | Path, kind: str = "networks") -> dict[str, Any]:
    """Read a checkpoint with what ``kind`` (a key of :data:`KEYS`) needs; a missing,
    corrupt, foreign or incomplete file raises :class:`InputError` saying why."""
    path = Path(path)
    if path.is_dir():
        path = path / "checkpoint.pt"
    if not path.is_file():
        raise InputError(f"{path}: no checkpoint there (expected a run folder or a .pt file)")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many types for a damaged file
        raise InputError(
            f"{path}: not a readable needsrl checkpoint ({type(err).__name__}: {err})"
        ) from err
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InputError(
            f"{path}: checkpoint format {found!r}; this needsrl reads format {FORMAT} "
            f"({FORMAT_NOTE}); train the run again"
        )
    missing = [k for k in KEYS[kind] if k not in data]
    if missing:
        use = "resume a run (only a run's checkpoint.pt can)" if kind == "resume" else "be loaded"
        raise InputError(f"{path}: holds no {', '.join(missing)}, so it cannot {use}")
    return data


def load_network(net: torch.nn.Module, state: dict[str, Any], source: str | Path) -> None:
    """``net.load_state_dict(state)``; a mismatch raises :class:`InputError` naming ``source``."""
    try:
        net.load_state_dict(state)
    except RuntimeError as err:
        first = str(err).strip().splitlines()
        raise InputError(
            f"{source}: its network does not fit this config's ({first[-1].strip()})"
        ) from err
