"""needsrl: needs-guided multi-robot decision making (ERG needs + independent PPO)."""

from __future__ import annotations

from typing import Any

from needsrl.configs import apply_overrides
from needsrl.env.tracking import TrackingEnv
from needsrl.env.vector import VectorTrackingEnv
from needsrl.policies import Policy
from needsrl.world.config import ROBOTS, TARGET, TEAM, UAV, UGV, EnvConfig, RobotConfig

__version__ = "0.3.0"


def make_env(
    config: EnvConfig | None = None,
    *,
    render_mode: str | None = None,
    target_policy: str | Policy | None = None,
    **overrides: Any,
) -> TrackingEnv:
    """The tracking world as a PettingZoo ``ParallelEnv``.

    ``overrides`` replace fields of ``config`` (default ``EnvConfig()``); dotted names reach
    nested robot settings through a dict, e.g. ``make_env(uav={"max_speed": 3.0})`` or
    ``make_env(**{"uav.max_speed": 3.0})``. ``target_policy`` (a name from
    ``needsrl.policies.POLICIES`` or a callable) lets the env drive the target, leaving
    ``uav_0`` and ``ugv_0`` as the agents.
    """
    return TrackingEnv(
        _resolve(config, overrides), render_mode=render_mode, target_policy=target_policy
    )


def make_vector_env(
    config: EnvConfig | None = None,
    num_envs: int = 8,
    *,
    workers: int = 0,
    target_policy: str | Policy | None = None,
    **overrides: Any,
) -> VectorTrackingEnv:
    """``num_envs`` worlds batched per agent (in-process, or over ``workers`` subprocesses).

    ``overrides`` as in :func:`make_env`.
    """
    return VectorTrackingEnv(
        _resolve(config, overrides), num_envs, target_policy=target_policy, workers=workers
    )


def _resolve(config: EnvConfig | None, overrides: dict[str, Any]) -> EnvConfig:
    config = config or EnvConfig()
    if not overrides:
        return config
    flat: dict[str, Any] = {}
    for key, value in overrides.items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    return apply_overrides(config, flat)


__all__ = [
    "ROBOTS",
    "TARGET",
    "TEAM",
    "UAV",
    "UGV",
    "EnvConfig",
    "RobotConfig",
    "TrackingEnv",
    "VectorTrackingEnv",
    "make_env",
    "make_vector_env",
    "__version__",
]
