"""Some of the contacts step's array passes as plain loops, compiled by
:mod:`.plant_kernels` (the numpy lines they replace stay the fallback and
the reference): the detection's horizontal speeds
(:func:`.contacts.horizontal_speed`), the pelvis drop carried into the
body root's translation (``foot_plant._plant``) and a limb's bend normals
(:func:`.plant_hints.bend_local`, whose mean stays numpy's own).  Each value is the numpy
path's expression on the same operands in the same order (``np.gradient``'s
differences, :func:`.quat.qrot3`'s terms), so the two agree bit for bit;
numpy spent ~0.4-0.5 ms on each in fancy-indexed copies and strided
component products of ``(F, ., 3)`` arrays at 2752 frames.
"""
from __future__ import annotations

import math

__all__ = ["speed_rows", "drop_rows", "bend_normals", "turned_normals"]


def speed_rows(pos, fps, out):
    """``out (F, E)``: the horizontal (XZ) speed of ``pos (F, E, 3)`` (``F >=
    2``): ``np.gradient``'s central differences (``/ 2.0``; one-sided at the
    ends, ``/ 1.0``) times ``fps``, then ``sqrt(gx * gx + gz * gz)``."""
    F = pos.shape[0]
    E = pos.shape[1]
    for e in range(E):
        for f in range(F):
            if f == 0:
                gx = (pos[1, e, 0] - pos[0, e, 0]) / 1.0
                gz = (pos[1, e, 2] - pos[0, e, 2]) / 1.0
            elif f == F - 1:
                gx = (pos[F - 1, e, 0] - pos[F - 2, e, 0]) / 1.0
                gz = (pos[F - 1, e, 2] - pos[F - 2, e, 2]) / 1.0
            else:
                gx = (pos[f + 1, e, 0] - pos[f - 1, e, 0]) / 2.0
                gz = (pos[f + 1, e, 2] - pos[f - 1, e, 2]) / 2.0
            gx = gx * fps
            gz = gz * fps
            out[f, e] = math.sqrt(gx * gx + gz * gz)


def drop_rows(W, drop, lp):
    """``lp (F, 3) += qrot3(qconj(W.T), (0, -drop, 0))``: the body root's
    translation lowered by ``drop (F,)`` in its parent's frame, ``W (4, F)``
    the parent's world rotations (:func:`.quat.qrot3` term for term: ``t = 2
    u x v``, ``v + w t + u x t``, ``u`` the conjugate's vector part)."""
    F = drop.shape[0]
    for f in range(F):
        w = W[0, f]
        ux = -W[1, f]
        uy = -W[2, f]
        uz = -W[3, f]
        vx = 0.0
        vy = -drop[f]
        vz = 0.0
        tx = 2.0 * (uy * vz - uz * vy)
        ty = 2.0 * (uz * vx - ux * vz)
        tz = 2.0 * (ux * vy - uy * vx)
        lp[f, 0] = lp[f, 0] + ((vx + w * tx) + (uy * tz - uz * ty))
        lp[f, 1] = lp[f, 1] + ((vy + w * ty) + (uz * tx - ux * tz))
        lp[f, 2] = lp[f, 2] + ((vz + w * tz) + (ux * ty - uy * tx))


def bend_normals(a, b, c, n, nn):
    """``n (3, m)``: ``(c - a) x (b - a)`` of the limb's joints ``a, b, c (3,
    m)``, and ``nn (m,)`` its length (``sqrt((x x + y y) + z z)``, numpy's
    sum over the first axis): :func:`.plant_hints.bend_local`'s first lines."""
    for f in range(a.shape[1]):
        ux, uy, uz = c[0, f] - a[0, f], c[1, f] - a[1, f], c[2, f] - a[2, f]
        vx, vy, vz = b[0, f] - a[0, f], b[1, f] - a[1, f], b[2, f] - a[2, f]
        x = uy * vz - uz * vy
        y = uz * vx - ux * vz
        z = ux * vy - uy * vx
        n[0, f] = x
        n[1, f] = y
        n[2, f] = z
        nn[f] = math.sqrt((x * x + y * y) + z * z)


def turned_normals(wa, n, nn, idx, out):
    """``out (3, k)``: the unit normals ``n[:, idx] / nn[idx]`` turned by the
    conjugates of the hip's rotations ``wa[:, idx] (4, .)``
    (:func:`.plant_hints.bend_local`'s ``_rot(_conj(..))``, term for term)."""
    for k in range(idx.shape[0]):
        f = idx[k]
        w = wa[0, f]
        ux, uy, uz = -wa[1, f], -wa[2, f], -wa[3, f]
        vx, vy, vz = n[0, f] / nn[f], n[1, f] / nn[f], n[2, f] / nn[f]
        tx = 2.0 * (uy * vz - uz * vy)
        ty = 2.0 * (uz * vx - ux * vz)
        tz = 2.0 * (ux * vy - uy * vx)
        out[0, k] = (vx + w * tx) + (uy * tz - uz * ty)
        out[1, k] = (vy + w * ty) + (uz * tx - ux * tz)
        out[2, k] = (vz + w * tz) + (ux * ty - uy * tx)
