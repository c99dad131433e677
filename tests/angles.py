"""Angles for tests, accurate down to the float64 floor.

``arccos`` of a normalised dot product cannot resolve small angles: one ulp
below 1 (1.1e-16) is already ``sqrt(2.2e-16) = 1.5e-8`` rad (8.5e-7 degrees),
so two bones that agree to the last bit can measure 1e-6 degrees or more on
one CPU and 0 on another.  ``atan2(|u x v|, u . v)`` is accurate to a few ulps
of the angle itself at every angle.
"""
from __future__ import annotations

import numpy as np

EPS = float(np.finfo(np.float64).eps)


def angle_rad(u, v) -> np.ndarray:
    """Angle (radians, in [0, pi]) between vectors ``u`` and ``v`` ``(..., 3)``."""
    u, v = np.asarray(u, np.float64), np.asarray(v, np.float64)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def direction_floor_rad(extent: float, length: float, depth: int) -> float:
    """Round-off bound (radians) of a bone direction taken as the difference of
    two world positions: each position, ``depth`` rotations and translations
    from the root and up to ``extent`` from the origin, carries about
    ``depth * eps * extent`` of error, so a bone of ``length`` turns by at most
    about ``2 * depth * eps * extent / length``."""
    return 2.0 * max(int(depth), 1) * EPS * float(extent) / float(length)
