"""Batched rotation and transform helpers: the one convention used everywhere.

Conventions (DESIGN.md):
- quaternions are ``(..., 4)`` float arrays, **w x y z**, unit length;
- a quaternion ``q`` rotates a column vector ``v`` as ``q v q*``; composing
  ``qmul(a, b)`` applies ``b`` first, then ``a`` (same as ``Ra @ Rb``);
- matrices are row-major ``(..., 3, 3)`` / ``(..., 4, 4)`` numpy arrays acting
  on column vectors (``p' = M @ p``); the renderer transposes once when it
  uploads them to OpenGL's column-major buffers.

Everything here is vectorised over arbitrary leading dimensions: there are no
Python loops over frames or joints.  Euler angles go through
``scipy.spatial.transform.Rotation`` (which stores ``x y z w``); the two
conversion functions below are the only place that reorders components.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "qidentity", "qmul", "qmul1", "qconj", "qnormalize", "qrot", "qslerp", "qcanon",
    "qbetween", "qfrom_axis_angle", "qangle", "quat_to_mat3", "mat3_to_quat",
    "quat_from_euler", "quat_to_euler", "compose_trs", "to_scipy", "from_scipy",
    "cross3", "qrot3",
]


def qidentity(shape=(), dtype=np.float64) -> np.ndarray:
    """Identity quaternions of the given leading shape: ``shape + (4,)``."""
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    q = np.zeros(shape + (4,), dtype=dtype)
    q[..., 0] = 1.0
    return q


def qmul(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` then ``a``), broadcasting."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    if out is None:
        shape = np.broadcast_shapes(a.shape, b.shape)
        out = np.empty(shape, dtype=np.result_type(a, b))
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    out[..., 0] = w
    out[..., 1] = x
    out[..., 2] = y
    out[..., 3] = z
    return out


def qmul1(a, b) -> np.ndarray:
    """``a * b`` for two single quaternions ``(4,)``: :func:`qmul`'s terms
    without its broadcasting set-up (build-time loops over joints call it)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def qconj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    out = q.copy()
    out[..., 1:] *= -1.0
    return out


def qnormalize(q: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Unit-length copy; zero quaternions become identity rather than NaN."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(n > eps, q / np.maximum(n, eps), 0.0)
    out[..., 0] = np.where(n[..., 0] > eps, out[..., 0], 1.0)
    return out


def qcanon(q: np.ndarray) -> np.ndarray:
    """Same rotation with ``w >= 0`` (quaternions double-cover rotations)."""
    return np.where(q[..., :1] < 0.0, -q, q)


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``.

    Uses ``v' = v + 2w (u x v) + 2 u x (u x v)`` (u = vector part), which is
    cheaper than building matrices and broadcasts over leading dimensions.
    """
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


# Small-vector kernels on (..., 3) / (..., 4) arrays, written out by component:
# np.cross and the general helpers cost several times more on these shapes.
def cross3(a, b):
    """Cross product of ``(..., 3)`` arrays (broadcasting), by component."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def qrot3(q, v):
    """:func:`qrot` on :func:`cross3`: rotate ``v (..., 3)`` by unit quaternions
    ``q (..., 4)``, broadcasting; faster on the small arrays of per-bone passes."""
    u = q[..., 1:]
    t = 2.0 * cross3(u, v)
    return v + q[..., :1] * t + cross3(u, t)


def qslerp(a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
    """Spherical linear interpolation from ``a`` (t=0) to ``b`` (t=1).

    Takes the short way round (flips ``b`` when ``a.b < 0``) and falls back to
    normalised lerp where the two are nearly equal, so it never divides by ~0.
    ``t`` broadcasts against the leading dimensions of ``a``/``b``.
    """
    t = np.asarray(t, dtype=np.float64)[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0.0, -b, b)
    d = np.abs(d)
    close = d > 0.9995
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    s_safe = np.where(close, 1.0, s)
    wa = np.where(close, 1.0 - t, np.sin((1.0 - t) * theta) / s_safe)
    wb = np.where(close, t, np.sin(t * theta) / s_safe)
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def qfrom_axis_angle(axis: np.ndarray, angle) -> np.ndarray:
    """Quaternion rotating by ``angle`` radians about unit ``axis (..., 3)``."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    axis = np.asarray(axis, dtype=np.float64)
    v = np.sin(half) * axis                       # (..., 3), broadcast shape
    w = np.broadcast_to(np.cos(half), v.shape[:-1] + (1,))
    return np.concatenate([w, v], axis=-1)


def qbetween(u: np.ndarray, v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Shortest-arc unit quaternion rotating direction ``u`` onto ``v``.

    Inputs need not be unit length.  Zero vectors give identity; opposite
    vectors rotate by pi about an axis perpendicular to ``u``.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    nu = np.linalg.norm(u, axis=-1, keepdims=True)
    nv = np.linalg.norm(v, axis=-1, keepdims=True)
    degenerate = (nu[..., 0] < eps) | (nv[..., 0] < eps)
    u = u / np.maximum(nu, eps)
    v = v / np.maximum(nv, eps)
    d = np.sum(u * v, axis=-1, keepdims=True)
    c = np.cross(u, v)
    q = np.concatenate([1.0 + d, c], axis=-1)
    # Opposite vectors: any axis perpendicular to u.
    opposite = d[..., 0] < -1.0 + 1e-9
    if np.any(opposite):
        alt = np.cross(u, np.array([1.0, 0.0, 0.0]))
        small = np.linalg.norm(alt, axis=-1) < 1e-6
        alt = np.where(small[..., None], np.cross(u, np.array([0.0, 1.0, 0.0])), alt)
        alt = alt / np.linalg.norm(alt, axis=-1, keepdims=True)
        q = np.where(opposite[..., None], np.concatenate([np.zeros_like(d), alt], axis=-1), q)
    q = qnormalize(q)
    q[degenerate] = (1.0, 0.0, 0.0, 0.0)
    return q


def qangle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians) between unit quaternions ``a`` and ``b``."""
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def quat_to_mat3(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` to rotation matrices ``(..., 3, 3)``."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty(q.shape[:-1] + (3, 3), dtype=q.dtype)
    m[..., 0, 0] = 1 - 2 * (yy + zz)
    m[..., 0, 1] = 2 * (xy - wz)
    m[..., 0, 2] = 2 * (xz + wy)
    m[..., 1, 0] = 2 * (xy + wz)
    m[..., 1, 1] = 1 - 2 * (xx + zz)
    m[..., 1, 2] = 2 * (yz - wx)
    m[..., 2, 0] = 2 * (xz - wy)
    m[..., 2, 1] = 2 * (yz + wx)
    m[..., 2, 2] = 1 - 2 * (xx + yy)
    return m


def to_scipy(q: np.ndarray) -> Rotation:
    """wxyz array -> scipy ``Rotation`` (which is xyzw)."""
    q = np.asarray(q, dtype=np.float64)
    return Rotation.from_quat(q.reshape(-1, 4)[:, [1, 2, 3, 0]])


def from_scipy(r: Rotation, shape=None) -> np.ndarray:
    """scipy ``Rotation`` -> wxyz array, reshaped to ``shape + (4,)`` if given."""
    q = np.atleast_2d(r.as_quat())[:, [3, 0, 1, 2]]
    return q.reshape(tuple(shape) + (4,)) if shape is not None else q


def mat3_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` to unit quaternions ``(..., 4)``, w >= 0."""
    m = np.asarray(m, dtype=np.float64)
    q = from_scipy(Rotation.from_matrix(m.reshape(-1, 3, 3)), m.shape[:-2])
    return qcanon(q)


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
