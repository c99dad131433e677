"""Quaternion and rotation kernels: the one home of every quaternion product,
conjugate, rotation of a vector, conversion and interpolation in the package.

Conventions (DESIGN.md):
- quaternions are **w x y z**, unit length where a rotation is meant;
- a quaternion ``q`` rotates a column vector ``v`` as ``q v q*``; composing
  ``qmul(a, b)`` applies ``b`` first, then ``a`` (same as ``Ra @ Rb``);
- matrices are row-major ``(..., 3, 3)`` acting on column vectors.

Three layouts, one set of formulas:
- **batched** ``(..., 4)`` / ``(..., 3)`` arrays, broadcasting over leading
  dimensions (``qmul``, ``qrot``, ``qslerp``, ...), with by-component
  variants suffixed ``3`` (``cross3``, ``qrot3``, ``qbetween3``) that skip
  numpy's general routines on the small arrays of per-bone passes;
- **component-major** ``(4, ...)`` arrays, suffixed ``_cm``: the layout of
  the FK and retarget hot paths, where each component is a contiguous row
  (docs/DESIGN.md "FK layout");
- **single** quaternions ``(4,)`` / 3-vectors ``(3,)``, suffixed ``1``: plain
  float math for build-time loops over joints, where numpy's per-call set-up
  dominated.

Every Hamilton product written out (``qmul``, ``qmul_cm``, ``qchain_step_cm``,
``qmul1``, ``qmul1_rows``) has the same terms in the same order, so the
layouts agree bit for bit; the expanded variants, the tables' matmuls and
the by-component ``qbetween3`` agree within rounding (tests/core/test_quat.py).
Euler angles and TRS composition are :mod:`.transforms`', skinning matrices
:mod:`.skinning`'s; ``scipy.spatial.transform.Rotation`` (which stores
``x y z w``) is reached only through :func:`to_scipy` / :func:`from_scipy`.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    # batched (..., 4)
    "qidentity", "qmul", "qconj", "qnormalize", "qcanon", "qrot", "qslerp", "qslerp_table",
    "qfrom_axis_angle", "qto_axis_angle", "qbetween", "qangle", "heading_angle", "quat_to_mat3", "mat3_to_quat",
    "to_scipy", "from_scipy", "qleft_mat", "qright_mat", "rotate_about_axis",
    # by component, small arrays
    "cross3", "dot3", "qrot3", "qbetween3",
    # tables
    "QMUL_TABLE", "QROT_TABLE",
    # component-major (4, ...)
    "qmul_cm", "qrot_y_cm", "qchain_step_cm",
    # single quaternions / 3-vectors
    "qmul1", "qmul1_rows", "qnormalize1", "qrot1", "cross1", "norm1", "qbetween1", "qfrom_axis_angle1",
]


# ====================================================================== batched (..., 4)
def qidentity(shape=(), dtype=np.float64) -> np.ndarray:
    """Identity quaternions of the given leading shape: ``shape + (4,)``."""
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    q = np.zeros(shape + (4,), dtype=dtype)
    q[..., 0] = 1.0
    return q


def qmul(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` then ``a``) of ``(..., 4)`` arrays,
    broadcasting; written into ``out`` when given."""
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


def qconj(q: np.ndarray) -> np.ndarray:
    """Conjugate of ``(..., 4)`` (the inverse of a unit quaternion), a copy."""
    out = q.copy()
    out[..., 1:] *= -1.0
    return out


def qnormalize(q: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Unit-length copy of ``(..., 4)``; zero quaternions become identity rather than NaN."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(n > eps, q / np.maximum(n, eps), 0.0)
    out[..., 0] = np.where(n[..., 0] > eps, out[..., 0], 1.0)
    return out


def qcanon(q: np.ndarray) -> np.ndarray:
    """Same rotations ``(..., 4)`` with ``w >= 0`` (quaternions double-cover rotations)."""
    return np.where(q[..., :1] < 0.0, -q, q)


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``.

    Uses ``v' = v + 2w (u x v) + 2 u x (u x v)`` (u = vector part), which is
    cheaper than building matrices and broadcasts over leading dimensions.
    """
    w = q[..., :1]
    u = q[..., 1:]
    v = np.asarray(v)
    t = 2.0 * cross3(u, v)  # np.cross's products without its set-up (~10 us a call: build-time loops)
    return v + w * t + cross3(u, t)


def qslerp(a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
    """Spherical linear interpolation from ``a`` (t=0) to ``b`` (t=1), ``(..., 4)``.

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


def qslerp_table(lr: np.ndarray):
    """Slerp between consecutive rows of ``lr (F, ...)``, tabulated: per pair
    ``(F-1, ...)`` the start ``q0 (..., 4)``, a unit ``v (..., 4)`` orthogonal
    to it and the angle ``theta (...)``, so that
    ``slerp(q0, q1, a) = q0 cos(a theta) + v sin(a theta)`` (short way round;
    ``v`` is 0 where the two are equal)."""
    q0, q1 = lr[:-1], lr[1:]
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0.0, -q1, q1)
    d = np.abs(d)
    orth = q1 - q0 * d
    sn = np.linalg.norm(orth, axis=-1, keepdims=True)
    v = np.where(sn > 1e-15, orth / np.maximum(sn, 1e-300), 0.0)
    return q0, v, np.arctan2(sn[..., 0], d[..., 0])


def qfrom_axis_angle(axis: np.ndarray, angle) -> np.ndarray:
    """Quaternions ``(..., 4)`` rotating by ``angle`` radians about unit ``axis (..., 3)``."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    axis = np.asarray(axis, dtype=np.float64)
    v = np.sin(half) * axis                       # (..., 3), broadcast shape
    w = np.broadcast_to(np.cos(half), v.shape[:-1] + (1,))
    return np.concatenate([w, v], axis=-1)


def qto_axis_angle(q: np.ndarray):
    """Inverse of :func:`qfrom_axis_angle`: unit axes ``(..., 3)`` and angles
    ``(...)`` in ``[0, 2 pi]`` of unit quaternions ``q (..., 4)``; zero axis and
    angle where ``q`` has no vector part (the identity)."""
    s = np.linalg.norm(q[..., 1:], axis=-1)
    some = s > 1e-15
    axis = np.where(some[..., None], q[..., 1:] / np.maximum(s, 1e-300)[..., None], 0.0)
    return axis, np.where(some, 2.0 * np.arctan2(s, q[..., 0]), 0.0)


def qbetween(u: np.ndarray, v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Shortest-arc unit quaternions ``(..., 4)`` rotating directions ``u`` onto
    ``v (..., 3)``.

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
    """Rotation angle ``(...)`` (radians) between unit quaternions ``a`` and ``b (..., 4)``."""
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def heading_angle(q: np.ndarray) -> np.ndarray:
    """Twist about +Y of rotations ``q (..., 4)`` (swing-twist), radians in ``(-pi, pi]``."""
    return 2.0 * np.arctan2(q[..., 2], q[..., 0])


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
    """wxyz array ``(..., 4)`` -> scipy ``Rotation`` (which is xyzw), flattened."""
    q = np.asarray(q, dtype=np.float64)
    return Rotation.from_quat(q.reshape(-1, 4)[:, [1, 2, 3, 0]])


def from_scipy(r: Rotation, shape=None) -> np.ndarray:
    """scipy ``Rotation`` -> wxyz array ``(n, 4)``, reshaped to ``shape + (4,)`` if given."""
    q = np.atleast_2d(r.as_quat())[:, [3, 0, 1, 2]]
    return q.reshape(tuple(shape) + (4,)) if shape is not None else q


def mat3_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` to unit quaternions ``(..., 4)``, w >= 0."""
    m = np.asarray(m, dtype=np.float64)
    q = from_scipy(Rotation.from_matrix(m.reshape(-1, 3, 3)), m.shape[:-2])
    return qcanon(q)


# Product matrices as gathers of components with signs: row r of ``L(a)`` holds
# the coefficients of component r of ``a * q`` in ``q``'s components.
_LEFT_IDX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_LEFT_NEG = np.array([[0, 1, 1, 1], [0, 0, 1, 0], [0, 0, 0, 1], [0, 1, 0, 0]], bool)
_RIGHT_NEG = np.array([[0, 1, 1, 1], [0, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0]], bool)


def qleft_mat(a: np.ndarray) -> np.ndarray:
    """``(..., 4, 4)`` matrices of ``q -> a * q`` (wxyz) for ``a (..., 4)``:
    ``qleft_mat(a) @ q == qmul(a, q)``; same dtype as ``a``."""
    m = np.asarray(a)[..., _LEFT_IDX]
    m[..., _LEFT_NEG] *= -1.0
    return m


def qright_mat(b: np.ndarray) -> np.ndarray:
    """``(..., 4, 4)`` matrices of ``q -> q * b`` (wxyz) for ``b (..., 4)``:
    ``qright_mat(b) @ q == qmul(q, b)``; same dtype as ``b``."""
    m = np.asarray(b)[..., _LEFT_IDX]
    m[..., _RIGHT_NEG] *= -1.0
    return m


def rotate_about_axis(axis, angle, v):
    """``v (N, M, 3)`` rotated by ``angle (N, M)`` radians about unit ``axis (M, 3)``
    (Rodrigues; a zero axis leaves ``v`` as it is)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    a = np.broadcast_to(axis, v.shape)
    cr = np.stack([a[..., 1] * v[..., 2] - a[..., 2] * v[..., 1], a[..., 2] * v[..., 0] - a[..., 0] * v[..., 2],
                   a[..., 0] * v[..., 1] - a[..., 1] * v[..., 0]], -1)
    return v * c + cr * s + a * (np.einsum("nmk,nmk->nm", a, v)[..., None] * (1.0 - c))


# ============================================================ by component, small arrays
# Written out by component: np.cross, np.dot and the general helpers cost
# several times more on the (..., 3) / (..., 4) arrays of per-bone passes.
def cross3(a, b):
    """Cross product of ``(..., 3)`` arrays (broadcasting), by component."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def dot3(a, b):
    """Dot product ``(...)`` of the first three components of ``(..., k)`` arrays, by component."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def qrot3(q, v):
    """:func:`qrot` on :func:`cross3`: rotate ``v (..., 3)`` by unit quaternions
    ``q (..., 4)``, broadcasting; faster on the small arrays of per-bone passes."""
    u = q[..., 1:]
    t = 2.0 * cross3(u, v)
    return v + q[..., :1] * t + cross3(u, t)


def qbetween3(u, v):
    """Shortest arc ``(..., 4)`` from ``u`` to ``v (..., 3)`` (any lengths,
    broadcasting), by component: ``(|u||v| + u.v, u x v)`` normalised.  Identity
    for a zero vector, a half turn about a perpendicular for opposite ones (those
    rows through :func:`qbetween`).  Not bit-equal to :func:`qbetween` (another
    formula), within rounding of it."""
    u, v = np.broadcast_arrays(u, v)
    q = np.empty(u.shape[:-1] + (4,))
    q[..., 0] = np.sqrt(dot3(u, u) * dot3(v, v)) + dot3(u, v)
    q[..., 1:] = cross3(u, v)
    n = np.sqrt(dot3(q, q) + q[..., 3] * q[..., 3])  # dot3 covers w, x, y: add z
    bad = n <= 1e-12 * q[..., 0].clip(min=0.0) + 1e-300
    bad |= q[..., 0] <= 1e-9 * n  # (nearly) opposite: the general routine picks the axis
    q /= np.where(bad, 1.0, n)[..., None]
    if bad.any():
        q[bad] = qbetween(u[bad], v[bad])
    return q


# ================================================================================ tables
def _qmul_table() -> np.ndarray:
    E = np.zeros((4, 4, 4))
    for i in range(4):
        for j in range(4):
            a = np.zeros(4); a[i] = 1.0
            b = np.zeros(4); b[j] = 1.0
            E[:, i, j] = qmul(a, b)
    return E.reshape(4, 16)


def _qrot_table() -> np.ndarray:
    K = np.zeros((4, 4, 9))
    w, x, y, z = range(4)

    def put(r, c, *terms):
        for coef, i, j in terms:
            K[i, j, 3 * r + c] += coef
    put(0, 0, (1, w, w), (1, x, x), (-1, y, y), (-1, z, z))
    put(0, 1, (2, x, y), (-2, w, z))
    put(0, 2, (2, x, z), (2, w, y))
    put(1, 0, (2, x, y), (2, w, z))
    put(1, 1, (1, w, w), (-1, x, x), (1, y, y), (-1, z, z))
    put(1, 2, (2, y, z), (-2, w, x))
    put(2, 0, (2, x, z), (-2, w, y))
    put(2, 1, (2, y, z), (2, w, x))
    put(2, 2, (1, w, w), (-1, x, x), (-1, y, y), (1, z, z))
    return K.reshape(16, 9)


#: ``(4, 16)``: ``qmul(a, b) = QMUL_TABLE @ outer(a, b).ravel()`` -- the product
#: as one matmul, for the crowd path's float32 batches.
QMUL_TABLE = _qmul_table()
#: ``(16, 9)``: for a unit quaternion ``q``, ``outer(q, q).ravel() @ QROT_TABLE``
#: is its rotation matrix, row-major -- two numpy calls instead of a dozen.
QROT_TABLE = _qrot_table()


# ================================================================ component-major (4, ...)
def qmul_cm(a, b):
    """Hamilton product ``a * b`` of component-major quaternions ``(4, ...)``,
    broadcasting; a fresh ``(4, ...)`` array."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def qrot_y_cm(q, v):
    """Y component ``(...)`` of vectors ``v (3, ...)`` rotated by unit quaternions
    ``q (4, ...)``, component-major, broadcasting: ``v'_y`` of
    ``v' = v + 2w (u x v) + 2 u x (u x v)``, expanded (heights need no x, z)."""
    w, x, y, z = q
    vx, vy, vz = v
    return vy + 2.0 * (vx * (w * z + x * y) + vz * (y * z - w * x) - vy * (x * x + z * z))


def qchain_step_cm(R, P, L, T, p, sl) -> None:
    """One FK step in place on component-major buffers: for the joints ``sl``
    (a slice or index array) with parents ``p``,
    ``R[:, sl] = R[:, p] * L[:, sl]`` and ``P[:, sl] = P[:, p] + R[:, p] T[:, sl] R[:, p]*``.

    ``R (4, J, N)`` world rotations, ``P (3, J, N)`` world positions, ``L (4, J, N)``
    local rotations, ``T (3, J, N)`` local offsets.  The product and the rotation
    share the parent's components, and every row is written straight into the
    buffers (no stacked temporaries): FK's hot loop, one call per depth level.
    """
    aw, ax, ay, az = R[0, p], R[1, p], R[2, p], R[3, p]
    bw, bx, by, bz = L[0, sl], L[1, sl], L[2, sl], L[3, sl]
    R[0, sl] = aw * bw - ax * bx - ay * by - az * bz
    R[1, sl] = aw * bx + ax * bw + ay * bz - az * by
    R[2, sl] = aw * by - ax * bz + ay * bw + az * bx
    R[3, sl] = aw * bz + ax * by - ay * bx + az * bw
    # v' = v + 2w (u x v) + 2 u x (u x v), u = parent's vector part
    vx, vy, vz = T[0, sl], T[1, sl], T[2, sl]
    tx = 2.0 * (ay * vz - az * vy)
    ty = 2.0 * (az * vx - ax * vz)
    tz = 2.0 * (ax * vy - ay * vx)
    P[0, sl] = P[0, p] + vx + aw * tx + (ay * tz - az * ty)
    P[1, sl] = P[1, p] + vy + aw * ty + (az * tx - ax * tz)
    P[2, sl] = P[2, p] + vz + aw * tz + (ax * ty - ay * tx)


# ======================================================== single quaternions / 3-vectors
# Build-time code on single quaternions and 3-vectors: plain float math, since
# numpy's per-call overhead (norm, cross, broadcasting set-up) on tiny arrays
# dominated alignment time.
def qmul1(a, b) -> np.ndarray:
    """``a * b`` for two single quaternions ``(4,)``: :func:`qmul`'s terms
    without its broadcasting set-up (build-time loops over joints call it)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def qmul1_rows(a, b):
    """``a * b`` for one quaternion ``a (4,)`` and rows ``b (n, 4)``: ``(n, 4)``
    (as :func:`qmul`, term for term, without its broadcasting set-up)."""
    aw, ax, ay, az = (float(c) for c in a)
    bw, bx, by, bz = b.T
    out = np.empty(b.shape)
    out[:, 0] = aw * bw - ax * bx - ay * by - az * bz
    out[:, 1] = aw * bx + ax * bw + ay * bz - az * by
    out[:, 2] = aw * by - ax * bz + ay * bw + az * bx
    out[:, 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def qnormalize1(q):
    """Unit-length copy of one non-zero quaternion ``(4,)``."""
    return q / math.sqrt(float(q @ q))


def norm1(v) -> float:
    """``np.linalg.norm(v)`` (no axis, no ord) bit for bit, as a float:
    numpy's own formula, ``sqrt(x.dot(x))`` of the raveled float64 array,
    without its ~3 us of dispatch (build-time loops over joints call it
    hundreds of times on a first sight).  Other dtypes go to numpy."""
    x = np.asarray(v)
    if x.dtype != np.float64:
        return float(np.linalg.norm(x))
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def cross1(a, b):
    """Cross product of two 3-vectors ``(3,)``."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def qrot1(q, v):
    """One 3-vector ``v (3,)`` rotated by one unit quaternion ``q (4,)``."""
    w, u = q[0], q[1:]
    t = 2.0 * cross1(u, v)
    return v + w * t + cross1(u, t)


def qbetween1(v, u) -> np.ndarray:
    """Shortest-arc quaternion ``(4,)`` turning direction ``v`` onto ``u`` (3-vectors,
    any lengths); identity for a zero vector, :func:`qbetween`'s perpendicular half
    turn for opposite ones."""
    nv, nu = math.sqrt(float(v @ v)), math.sqrt(float(u @ u))
    if nv == 0.0 or nu == 0.0:
        return qidentity()
    v, u = v / nv, u / nu
    d = float(v @ u)
    if d < -1.0 + 1e-9:
        return qbetween(v, u)  # opposite: any perpendicular axis
    return qnormalize1(np.concatenate([[1.0 + d], cross1(v, u)]))


def qfrom_axis_angle1(axis, angle) -> np.ndarray:
    """One quaternion ``(4,)``: ``angle`` radians about unit ``axis (3,)``."""
    return np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * np.asarray(axis, float)])

