"""Analytic two-bone IK, vectorised over frames (used by the gait planner).

Convention: the skeletons here have identity rest rotations, so a joint's
rest world frame is the world frame and its bone's rest direction is its
child's offset.  A bone's world rotation is then fixed by two directions:
where the bone points and where its hinge axis points.
"""
from __future__ import annotations

import numpy as np

from ..core.quat import mat3_to_quat

__all__ = ["two_bone_ik", "frame_rotation"]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def frame_rotation(dir_rest, hinge_rest, dir_now, hinge_now) -> np.ndarray:
    """Rotations ``(..., 4)`` wxyz taking ``dir_rest -> dir_now`` and ``hinge_rest -> hinge_now``.

    The hinges must be perpendicular to their directions (unit or not); the
    rotation maps the right-handed frame ``[d, h, d x h]`` onto the other.
    """
    def frame(d, h):
        d = _unit(np.asarray(d, float))
        h = _unit(np.asarray(h, float) - np.sum(np.asarray(h, float) * d, -1, keepdims=True) * d)
        return np.stack(np.broadcast_arrays(d, h, np.cross(d, h)), axis=-1)  # columns
    f_rest = frame(dir_rest, hinge_rest)
    f_now = frame(dir_now, hinge_now)
    return mat3_to_quat(f_now @ np.swapaxes(f_rest, -1, -2))


def two_bone_ik(root, target, l1: float, l2: float, hinge, bend: float, reach: float = 0.999):
    """Middle-joint positions for chains ``root -> mid -> target``.

    root, target: ``(..., 3)`` world positions of the first and last joint;
    l1, l2: bone lengths; hinge: ``(..., 3)`` preferred hinge axis (the
    chain bends in the plane perpendicular to it, through root and target);
    bend: +1 bends the middle joint towards ``d x hinge`` (a knee forward for
    hinge +X and a leg pointing down), -1 the other way.
    Targets out of reach are pulled in to ``reach * (l1 + l2)`` (the
    returned ``reached`` flag says where).

    Returns ``(mid (..., 3), hinge_now (..., 3) unit, reached (...,) bool)``.
    """
    root = np.asarray(root, float)
    target = np.asarray(target, float)
    v = target - root
    dist = np.linalg.norm(v, axis=-1)
    d = _unit(v)
    lo, hi = abs(l1 - l2) * 1.001 + 1e-9, reach * (l1 + l2)
    reached = (dist >= lo) & (dist <= hi)
    dc = np.clip(dist, lo, hi)
    cos_a = np.clip((l1 * l1 + dc * dc - l2 * l2) / (2.0 * l1 * dc), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    h = np.asarray(hinge, float)
    h = _unit(h - np.sum(h * d, -1, keepdims=True) * d)
    b = bend * np.cross(d, h)
    mid = root + l1 * (cos_a[..., None] * d + sin_a[..., None] * b)
    return mid, h, reached
