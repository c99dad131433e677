"""Signed-distance primitives for the built-in characters' bodies.

Each primitive is a shape in the rest pose's world space, owned by one
joint (the bone it moves with; skin weights come from which primitive a
vertex lies on) and with a blend radius ``k`` for the polynomial smooth
minimum that joins it to what came before.  Distances are in metres,
negative inside.  All functions take points ``(..., 3)`` and return
``(...)``.  Formulas after Inigo Quilez's distance-function notes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Prim", "round_cone", "ellipsoid", "round_box", "smin", "smax", "union", "clip_floor"]


@dataclass(frozen=True)
class Prim:
    """One body part: ``kind`` in {"cone", "ellipsoid", "box"} with its params."""
    kind: str
    params: tuple
    owner: str
    k: float = 0.03

    def dist(self, p: np.ndarray) -> np.ndarray:
        return _KINDS[self.kind](p, *self.params)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box ``(lo, hi)`` that holds the shape."""
        if self.kind == "cone":
            a, b, ra, rb = self.params
            a, b = np.asarray(a, float), np.asarray(b, float)
            r = max(ra, rb)
            return np.minimum(a, b) - r, np.maximum(a, b) + r
        c, half = np.asarray(self.params[0], float), np.asarray(self.params[1], float)
        ext = float(np.linalg.norm(half)) if self.kind == "box" else float(np.max(half))
        if self.kind == "box":
            ext += self.params[3]
        return c - ext, c + ext


def round_cone(p, a, b, ra: float, rb: float):
    """Capsule from ``a`` (radius ``ra``) to ``b`` (radius ``rb``), exact distance."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    ba = b - a
    l2 = float(ba @ ba)
    rr = ra - rb
    a2 = l2 - rr * rr
    il2 = 1.0 / l2
    pa = p - a
    y = pa @ ba
    z = y - l2
    xv = pa * l2 - y[..., None] * ba
    x2 = np.sum(xv * xv, axis=-1)
    y2 = y * y * l2
    z2 = z * z * l2
    k = np.sign(rr) * rr * rr * x2
    d_mid = (np.sqrt(x2 * a2 * il2) + y * rr) * il2 - ra
    d_b = np.sqrt(x2 + z2) * il2 - rb
    d_a = np.sqrt(x2 + y2) * il2 - ra
    out = np.where(np.sign(z) * a2 * z2 > k, d_b, np.where(np.sign(y) * a2 * y2 < k, d_a, d_mid))
    return out


def _local(p, center, rot):
    q = p - np.asarray(center, float)
    return q if rot is None else q @ np.asarray(rot, float)   # world -> local: R^T q


def ellipsoid(p, center, radii, rot=None):
    """Ellipsoid (approximate distance, exact on the surface); ``rot`` maps local -> world."""
    q = _local(p, center, rot)
    r = np.asarray(radii, float)
    k0 = np.linalg.norm(q / r, axis=-1)
    k1 = np.linalg.norm(q / (r * r), axis=-1)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


def round_box(p, center, half, rot=None, rounding: float = 0.0):
    """Box of half-sizes ``half`` (plus ``rounding``), exact distance."""
    q = np.abs(_local(p, center, rot)) - np.asarray(half, float)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(np.max(q, axis=-1), 0.0)
    return outside + inside - rounding


_KINDS = {"cone": round_cone, "ellipsoid": ellipsoid, "box": round_box}


def smin(a, b, k: float):
    """Polynomial smooth minimum (C1); equals ``min`` where ``|a - b| >= k``."""
    if k <= 0.0:
        return np.minimum(a, b)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def smax(a, b, k: float):
    """Smooth maximum (a rounded intersection); never below ``max(a, b)``."""
    return -smin(-a, -b, k)


FLOOR_K = 0.008  # rounding of the sole's edge, metres


def clip_floor(d, y, floor: float | None):
    """Cut the shape by the half-space ``y >= floor``: flat soles that stand on the
    ground in the rest pose instead of smooth-union bulges below it."""
    return d if floor is None else smax(d, floor - y, FLOOR_K)


def union(prims, p: np.ndarray, floor: float | None = None) -> np.ndarray:
    """Distance of the smooth union of ``prims`` at points ``p (..., 3)`` (in order),
    cut at ``y = floor`` when given."""
    d = None
    for pr in prims:
        di = pr.dist(p)
        d = di if d is None else smin(d, di, pr.k)
    return clip_floor(d, p[..., 1], floor)
