"""Euler angles and TRS matrices: the rotation helpers that are not quaternion
kernels (those are :mod:`.quat`'s, with the conventions).

- quaternions are ``(..., 4)`` **w x y z**; Euler angles are degrees in a
  BVH channel order;
- matrices are row-major ``(..., 4, 4)`` numpy arrays acting on column
  vectors (``p' = M @ p``); the renderer transposes once when it uploads them
  to OpenGL's column-major buffers.

Vectorised over arbitrary leading dimensions: no Python loops over frames or
joints.  Euler -> quaternion is computed here (a hot path of BVH loading);
quaternion -> Euler goes through ``scipy.spatial.transform.Rotation`` by
:func:`.quat.to_scipy`.
"""
from __future__ import annotations

import numpy as np

from .quat import quat_to_mat3, to_scipy

__all__ = ["quat_from_euler", "euler_components", "quat_to_euler", "compose_trs"]


def quat_from_euler(order: str, angles_deg: np.ndarray) -> np.ndarray:
    """Intrinsic Euler angles to quaternions, BVH style.

    ``order`` lists axes in channel order, e.g. ``"ZYX"`` for channels
    ``Zrotation Yrotation Xrotation``, meaning ``R = Rz @ Ry @ Rx`` (scipy's
    *intrinsic*, upper-case convention, which the tests check this against).
    ``angles_deg (..., len(order))`` are in the same order, 1 to 3 axes, any
    axis sequence (repeats allowed).

    Computed here as a product of elementary half-angle quaternions rather than
    through ``Rotation.from_euler``: for the 85k rotations of a 2752-frame CMU
    clip scipy takes ~80 ms, this ~3 ms, and BVH loading is a hot path.
    """
    a = np.asarray(angles_deg, dtype=np.float64)
    if a.shape[-1] != len(order):
        raise ValueError(f"{len(order)} Euler axes but angles of shape {a.shape}")
    return np.ascontiguousarray(np.moveaxis(euler_components(order, np.moveaxis(a, -1, 0)), 0, -1))


def euler_components(order: str, angles_deg_cm: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Component-major core of :func:`quat_from_euler`.

    ``angles_deg_cm (k, ...)`` holds one row per axis; returns ``(4, ...)``
    wxyz, written into ``out`` when given (e.g. rows of a loader's block).
    Loaders that already hold channel columns call this directly and skip
    two transposes.

    The product of the first two elementary quaternions is written in closed
    form (4 products instead of a full quaternion product with zeros), each
    further axis is applied in place with two scratch rows, and ``sin``
    overwrites the half angles.  Fewer fresh arrays matter as much as fewer
    operations here: on this project's VM each first touch of new memory
    costs a page fault, and the allocating version spent ~3 ms of its ~9 on
    them for a CMU clip's 85k rotations.
    """
    a = np.asarray(angles_deg_cm, np.float64)
    lead = a.shape[1:]
    if out is None and a.ndim < 2:
        # One rotation: the in-place steps below need rows that are views,
        # not numpy scalars, so work on a (k, 1) column and unwrap.
        return euler_components(order, a.reshape(-1, 1))[:, 0]
    h = np.multiply(a, np.pi / 360.0)  # half angles, radians
    C = np.cos(h)
    S = np.sin(h, out=h)
    axes = ["XYZ".index(ax) for ax in order.upper()]
    q = np.empty((4,) + lead) if out is None else out
    i0 = axes[0]
    if len(axes) >= 2 and axes[1] != i0:
        i1 = axes[1]
        i2 = 3 - i0 - i1
        c0, s0, c1, s1 = C[0], S[0], C[1], S[1]
        np.multiply(c0, c1, out=q[0])
        np.multiply(s0, c1, out=q[1 + i0])
        np.multiply(c0, s1, out=q[1 + i1])
        np.multiply(s0, s1, out=q[1 + i2])
        if (i1 - i0) % 3 != 1:  # e_i0 x e_i1 = +e_i2 for (X,Y), (Y,Z), (Z,X), else -e_i2
            np.negative(q[1 + i2], out=q[1 + i2])
        start = 2
    else:
        q[0] = C[0]
        q[1:] = 0.0
        q[1 + i0] = S[0]
        start = 1
    if start < len(axes):
        ta, tb = np.empty_like(C[0]), np.empty_like(C[0])
    for k in range(start, len(axes)):
        # q <- q * e, e = (c, s on axis i); (i, j, l) cyclic:
        #   w' = w c - v_i s    v_i' = v_i c + w s
        #   v_j' = v_j c + v_l s    v_l' = v_l c - v_j s
        c, s, i = C[k], S[k], axes[k]
        j, l = (i + 1) % 3, (i + 2) % 3
        w, vi, vj, vl = q[0], q[1 + i], q[1 + j], q[1 + l]
        np.multiply(w, s, out=ta)
        np.multiply(vi, s, out=tb)
        w *= c
        w -= tb
        vi *= c
        vi += ta
        np.multiply(vj, s, out=ta)
        np.multiply(vl, s, out=tb)
        vj *= c
        vj += tb
        vl *= c
        vl -= ta
    return q


def quat_to_euler(order: str, q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`quat_from_euler`: degrees ``(..., 3)`` in ``order``."""
    q = np.asarray(q, dtype=np.float64)
    import warnings
    with warnings.catch_warnings():
        # Gimbal lock is fine for export: scipy still returns a valid solution.
        warnings.simplefilter("ignore", UserWarning)
        e = to_scipy(q).as_euler(order.upper(), degrees=True)
    return e.reshape(q.shape[:-1] + (len(order),))


def compose_trs(t: np.ndarray, q: np.ndarray, s: np.ndarray | None = None) -> np.ndarray:
    """Translation ``(...,3)``, rotation ``(...,4)``, optional scale -> ``(...,4,4)``."""
    r = quat_to_mat3(q)
    if s is not None:
        r = r * np.asarray(s)[..., None, :]
    shape = np.broadcast_shapes(r.shape[:-2], np.shape(t)[:-1])
    m = np.zeros(shape + (4, 4), dtype=np.float64)
    m[..., :3, :3] = r
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m
