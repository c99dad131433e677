"""Single quaternions ``(w, x, y, z)`` and 3-vectors as tuples of Python floats.

Build-time loops over joints (:mod:`.alignment`) call these hundreds of times
on a first sight, where numpy's per-call set-up on ``(3,)`` / ``(4,)`` arrays
cost more than the arithmetic.  Each function does the operations of its
numpy counterpart in :mod:`.quat` (``qrot1``, ``qmul1``, ``qbetween1``,
``qfrom_axis_angle1``, ``mat3_to_quat``) in the same order, and numpy's dot,
sum and norm of 3 or 4 terms add left to right, so the results are the same
bits (tests/core/test_alignment_exact.py).
"""
from __future__ import annotations

import math

import numpy as np

from .quat import mat3_to_quat, qbetween

__all__ = ["QID", "sub3t", "norm3t", "dist3t", "unit3t", "qrot3t", "qmul4t", "qaxis_angle_t", "qbetween3t",
           "mat3_to_quat_exact1"]

QID = (1.0, 0.0, 0.0, 0.0)


def sub3t(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def norm3t(a) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def dist3t(a, b) -> float:
    x, y, z = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return math.sqrt(x * x + y * y + z * z)


def unit3t(a):
    n = norm3t(a)
    return (a[0] / n, a[1] / n, a[2] / n) if n > 0 else tuple(a)


def qrot3t(q, v):
    """:func:`.quat.qrot1` on floats: ``v + w t + u x t``, ``t = 2 u x v``."""
    w, x, y, z = q
    v0, v1, v2 = v
    t0, t1, t2 = 2.0 * (y * v2 - z * v1), 2.0 * (z * v0 - x * v2), 2.0 * (x * v1 - y * v0)
    return (v0 + w * t0 + (y * t2 - z * t1), v1 + w * t1 + (z * t0 - x * t2), v2 + w * t2 + (x * t1 - y * t0))


def qmul4t(a, b):
    """:func:`.quat.qmul1` on floats."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qaxis_angle_t(axis, angle):
    """:func:`.quat.qfrom_axis_angle1` on floats."""
    s = math.sin(0.5 * angle)
    return (math.cos(0.5 * angle), s * axis[0], s * axis[1], s * axis[2])


def qbetween3t(v, u):
    """:func:`.quat.qbetween1` on floats (its numpy fallback for opposite directions)."""
    nv, nu = norm3t(v), norm3t(u)
    if nv == 0.0 or nu == 0.0:
        return QID
    v0, v1, v2 = v[0] / nv, v[1] / nv, v[2] / nv
    u0, u1, u2 = u[0] / nu, u[1] / nu, u[2] / nu
    d = v0 * u0 + v1 * u1 + v2 * u2
    if d < -1.0 + 1e-9:
        return tuple(qbetween(np.array([v0, v1, v2]), np.array([u0, u1, u2])).tolist())  # any perpendicular axis
    q = (1.0 + d, v1 * u2 - v2 * u1, v2 * u0 - v0 * u2, v0 * u1 - v1 * u0)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def mat3_to_quat_exact1(m) -> np.ndarray:
    """:func:`mat3_to_quat` of one rotation matrix ``(3, 3)``, bit for bit, on
    Python floats: scipy's ``from_matrix`` (the largest of the diagonal and
    the trace picks the formula, first on ties; normalised; then ``w >= 0``)
    without its ~50 us of set-up (the alignment's Kabsch fits call it once per
    branching joint).  A matrix that scipy would orthogonalise first (its
    Gram matrix off the identity by more than ~1e-12) goes to scipy itself."""
    (a, b, c), (d, e, f), (g, h, i) = (tuple(float(x) for x in r) for r in m)
    # Gram matrix against the identity, inside scipy's isclose(atol=1e-12) with room.
    if max(abs(a * a + b * b + c * c - 1.0), abs(d * d + e * e + f * f - 1.0), abs(g * g + h * h + i * i - 1.0),
           abs(a * d + b * e + c * f), abs(a * g + b * h + c * i), abs(d * g + e * h + f * i)) > 5e-13:
        return mat3_to_quat(np.asarray(m, dtype=np.float64))
    tr = a + e + i
    k = max(range(4), key=(a, e, i, tr).__getitem__)
    if k == 0:
        x, y, z, w = 1 - tr + 2 * a, d + b, g + c, h - f
    elif k == 1:
        x, y, z, w = b + d, 1 - tr + 2 * e, h + f, c - g
    elif k == 2:
        x, y, z, w = c + g, f + h, 1 - tr + 2 * i, d - b
    else:
        x, y, z, w = h - f, c - g, d - b, 1 + tr
    n = math.sqrt(x * x + y * y + z * z + w * w)
    s = 1.0 if w / n >= 0.0 else -1.0  # qcanon: w >= 0 (keeps -0.0 as scipy's path does)
    return np.array([s * (w / n), s * (x / n), s * (y / n), s * (z / n)])
