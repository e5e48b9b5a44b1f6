"""Checkpoints: written atomically, read with ``torch.load(weights_only=True)``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from needsrl.agents.config import LEARNING_ONLY
from needsrl.configs import InputError, to_dict, write_atomic
from needsrl.training.config import RESUMABLE, TrainConfig
from needsrl.world.config import TARGET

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
    """Write ``payload`` to ``path`` as a checkpoint (:func:`save_torch_atomic`)."""
    save_torch_atomic(path, {"format": FORMAT, **payload})


def save_torch_atomic(path: str | Path, data: Any) -> None:
    """``torch.save`` ``data`` to ``path`` via a temporary file, fsync and rename: never torn,
    even by a power loss."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda f: torch.save(data, f))


def load_checkpoint(path: str | Path, kind: str = "networks") -> dict[str, Any]:
    """Read a checkpoint with what ``kind`` (a key of :data:`KEYS`) needs; a missing,
    corrupt, foreign or incomplete file raises :class:`InputError` saying why."""
    path = Path(path)
    if path.is_dir():
        path = path / "checkpoint.pt"
    if not path.is_file():
        if (path.parent / "record.json").exists():
            raise InputError(
                f"{path.parent}: a run record (needsrl archive), which keeps no networks; "
                "this needs the run folder itself"
            )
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


def config_differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Dotted names of fields whose values differ between two config dicts."""
    out = []
    for k in sorted(set(a) | set(b)):
        if isinstance(a.get(k), dict) and isinstance(b.get(k), dict):
            out += config_differences(a[k], b[k], f"{prefix}{k}.")
        elif a.get(k) != b.get(k):
            out.append(f"{prefix}{k}")
    return out


def with_defaults(saved: dict, defaults: dict) -> dict:
    """``saved`` (a config dict) with the fields it lacks taken from ``defaults``: a field
    added after a checkpoint was written defaults to the behaviour before it existed."""
    out = dict(saved)
    for k, v in defaults.items():
        if k not in out:
            out[k] = v
        elif isinstance(v, dict) and isinstance(out[k], dict):
            out[k] = with_defaults(out[k], v)
    return out


def check_belongs(
    ckpt: dict[str, Any], config: dict, source: str | Path, against: str, ignore: tuple = ()
) -> None:
    """Refuse ``ckpt`` unless this version wrote it and its config equals ``config`` (a
    config dict, ``against`` names where it came from) but for the dotted names in
    ``ignore``. Fields the checkpoint's config lacks count as their defaults."""
    from needsrl import __version__  # local: the package imports this module

    if ckpt["version"] != __version__:
        raise InputError(
            f"{source}: written by needsrl {ckpt['version']}, this is {__version__}; "
            "train the run again"
        )
    defaults = {k: v for k, v in to_dict(TrainConfig()).items() if k in config}
    saved = with_defaults(ckpt["config"], defaults)
    diff = [d for d in config_differences(saved, config) if d not in ignore]
    if diff:
        raise InputError(
            f"{source}: its config differs in {', '.join(diff)} from {against}"
            + (f"; only {', '.join(ignore)} may differ" if ignore else "")
        )


def load_network(net: torch.nn.Module, state: dict[str, Any], source: str | Path) -> None:
    """``net.load_state_dict(state)``; a mismatch raises :class:`InputError` naming ``source``."""
    try:
        net.load_state_dict(state)
    except RuntimeError as err:
        first = str(err).strip().splitlines()
        raise InputError(
            f"{source}: its network does not fit this config's ({first[-1].strip()})"
        ) from err


def read_resume(out: Path, cfg: TrainConfig) -> dict[str, Any]:
    """The checkpoint a resume of ``out`` starts from, checked against ``cfg`` and this
    version before any world is built (a refused resume holds no Bullet client)."""
    data = load_checkpoint(out / "checkpoint.pt", kind="resume")
    check_belongs(data, to_dict(cfg), out / "checkpoint.pt", "the resumed config", ignore=RESUMABLE)
    return data


def read_frozen(cfg: TrainConfig) -> dict[str, Any]:
    """The checkpoint whose target network plays a frozen target: it must hold one, for
    this version, the same env and the same target_agent as this run, but for the fields
    that only shaped how that target learned (``LEARNING_ONLY``)."""
    frozen = load_checkpoint(cfg.target_checkpoint)
    if TARGET not in frozen["networks"]:
        raise InputError(
            f"target_checkpoint: {cfg.target_checkpoint} holds no target network "
            "(its run played a scripted target); pick a run whose target learned"
        )
    parts = ("env", "target_agent")
    mine = {k: v for k, v in to_dict(cfg).items() if k in parts}
    theirs = {k: v for k, v in frozen["config"].items() if k in parts}
    check_belongs(
        {"version": frozen["version"], "config": theirs},
        mine,
        f"target_checkpoint {cfg.target_checkpoint}",
        "this run's env and target_agent",
        ignore=tuple(f"target_agent.{f}" for f in LEARNING_ONLY),
    )
    return frozen
