"""The tracking environment (PettingZoo Parallel API) and its vector form."""

from needsrl.env.core import Batch, TrackingCore
from needsrl.env.tracking import TrackingEnv
from needsrl.env.vector import VectorTrackingEnv

__all__ = ["Batch", "TrackingCore", "TrackingEnv", "VectorTrackingEnv"]
