"""The tracking environment (PettingZoo Parallel API) and its vector form."""

from needsrl.env.tracking import TrackingEnv

__all__ = ["TrackingEnv"]
