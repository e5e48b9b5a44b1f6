"""Geometry of axis-aligned square obstacles, vectorised over points and obstacles.

Planar except :func:`sight_blocked`, the 3-D line of sight of the occluded scenario.
"""

from __future__ import annotations

import numpy as np


def point_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance from each point ``[..., 2]`` to each box ``lo/hi [N, 2]``: ``[..., N]``.

    Zero for a point inside a box.
    """
    p = points[..., None, :]
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.sqrt((d * d).sum(-1))


def wall_distance(points: np.ndarray, half: float) -> np.ndarray:
    """Distance from each point ``[..., 2]`` to the four arena walls ``[..., 4]``."""
    return np.concatenate([points + half, half - points], axis=-1)


def segment_hits_box(p0: np.ndarray, p1: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether the segments ``p0 -> p1`` (``[..., D]``) cross each box: ``[..., N]`` bool.

    Slab test on the parametric segment ``p0 + t (p1 - p0)``, ``t`` in [0, 1]. One axis at
    a time on ``[..., N]`` arrays: a reduction over a trailing axis of 2 or 3 costs numpy
    several times the arithmetic (the same operations, so the same answers).
    """
    d = p1 - p0
    enter = leave = None
    for k in range(d.shape[-1]):
        dk, ok = d[..., k, None], p0[..., k, None]
        lk, hk = lo[..., k], hi[..., k]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / dk
            t0 = (lk - ok) * inv
            t1 = (hk - ok) * inv
        tmin, tmax = np.minimum(t0, t1), np.maximum(t0, t1)
        parallel = dk == 0
        if parallel.any():  # a zero direction component: inside the slab for all t, or never
            inside = (ok >= lk) & (ok <= hk)
            tmin = np.where(parallel, np.where(inside, -np.inf, np.inf), tmin)
            tmax = np.where(parallel, np.where(inside, np.inf, -np.inf), tmax)
        enter = tmin if enter is None else np.maximum(enter, tmin)
        leave = tmax if leave is None else np.minimum(leave, tmax)
    return np.maximum(enter, 0.0) <= np.minimum(leave, 1.0)


def sight_blocked(
    eyes: np.ndarray, points: np.ndarray, lo: np.ndarray, hi: np.ndarray, heights: np.ndarray
) -> np.ndarray:
    """Whether each 3-D segment ``eyes -> points`` (``[..., 3]``) passes through any box:
    ``[...]`` bool. One definition of sight shared by the UAV's map and its robot detection.

    Boxes are ``[lo, hi]`` (``[..., M, 2]``) in x, y times ``[0, heights]`` (``[..., M]``)
    in z, broadcast against ``eyes[..., None, :]``; the planar slab test of
    :func:`segment_hits_box` works in any dimension, so this is that test in 3-D.
    """
    lo3 = np.concatenate([lo, np.zeros_like(heights)[..., None]], -1)
    hi3 = np.concatenate([hi, heights[..., None]], -1)
    return segment_hits_box(eyes, points, lo3, hi3).any(-1)


def rotation(heading: float) -> np.ndarray:
    """2x2 matrix taking robot-frame (forward, left) vectors to the world frame."""
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s], [s, c]])
