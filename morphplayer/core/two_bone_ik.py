"""Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist), vectorised over frames.

:func:`solve_two_bone` takes the world positions of a chain's three joints
``a`` (hip), ``b`` (knee), ``c`` (ankle) and a target ``t``, all ``(N, 3)``,
and returns two world-space rotations ``(N, 4)`` wxyz:

- ``qa``: applied about ``a`` to everything from ``a`` down (the thigh);
- ``qb``: applied about ``b`` to everything from ``b`` down (the shin), *in
  place of* ``qa`` (it already contains it: ``qb = q_swing * q_knee * q_hip``).

The solve, in the manner of the classic analytic two-bone IK (Holden's
"Simple Two Joint IK"): the law of cosines gives the hip and knee angles
that put the ankle at distance ``|t - a|`` from the hip; both are turned
about the normal of the limb's own plane ``(c - a) x (b - a)``, so the knee
stays in that plane (its pole kept); then one shortest-arc swing about the
hip turns the ankle onto the target.  A straight limb has no plane: there
the caller's ``normal`` hint (``(N, 3)``, the plane normal the limb bends
about, e.g. from frames where it is bent) is used.  Bone lengths are never
changed: only rotations are returned.  A target out of reach (farther than
``|ab| + |bc|`` or nearer than ``||ab| - |bc||``) gets the nearest reachable
point on the line from the hip, so the chain points at it.

:func:`apply_chain` turns those rotations into new local rotations of the
three joints (the ankle keeping its world rotation, so a planted foot keeps
its orientation), with any joints between (twist bones) kept as they are.

numpy only.
"""
from __future__ import annotations

import numpy as np

from .quat import qbetween3

__all__ = ["solve_two_bone", "apply_chain", "solve_two_bone_cm", "apply_chain_cm"]


# Component-major helpers: quaternions ``(4, N)``, vectors ``(3, N)`` (rows
# contiguous: the per-frame passes stream rows instead of striding columns).
def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u, v):
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))   # rows written in place: no stacking copy
    out[0] = u[1] * v[2] - u[2] * v[1]
    out[1] = u[2] * v[0] - u[0] * v[2]
    out[2] = u[0] * v[1] - u[1] * v[0]
    return out


def _qm(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def _qc(q):
    out = -q
    out[0] = q[0]
    return out


def _qr(q, v):
    u = q[1:]
    t = 2.0 * _cross(u, v)
    return v + q[0] * t + _cross(u, t)


def _qaxis(n, angle):
    h = 0.5 * angle
    s = np.sin(h)
    return np.array([np.cos(h), n[0] * s, n[1] * s, n[2] * s])


def _qbetween(u, v):
    """Shortest arcs ``(4, N)`` from ``u`` to ``v (3, N)`` (:func:`.quat.qbetween3`'s formula;
    its degenerate rows through it)."""
    q = np.empty((4, u.shape[1]))
    q[0] = np.sqrt(_dot(u, u) * _dot(v, v)) + _dot(u, v)
    q[1:] = _cross(u, v)
    n = np.sqrt((q * q).sum(0))
    bad = (n <= 1e-12 * q[0].clip(min=0.0) + 1e-300) | (q[0] <= 1e-9 * n)
    q /= np.where(bad, 1.0, n)
    if bad.any():
        q[:, bad] = qbetween3(u[:, bad].T, v[:, bad].T).T
    return q


def _norm(v):
    return np.sqrt(_dot(v, v))


def solve_two_bone_cm(a, b, c, t, normal=None):
    """:func:`solve_two_bone` on component-major arrays: positions ``(3, N)``,
    normal ``(3, N)`` or None; returns ``(qa, qb)`` as ``(4, N)``."""
    ab, bc, ac, at = b - a, c - b, c - a, t - a
    l1, l2, lac, lat = _norm(ab), _norm(bc), _norm(ac), _norm(at)
    # The bend plane's normal: the limb's own, else the hint, else any.
    n = _cross(ac, ab)
    nn = _norm(n)
    straight = nn <= 1e-9 * np.maximum(l1 * l2, 1e-300)
    if np.any(straight):
        uac = ac / np.maximum(lac, 1e-300)
        hint = np.broadcast_to(np.array([[0.0], [0.0], [1.0]]) if normal is None else normal, n.shape)
        h = hint - _dot(hint, uac) * uac          # the hint's component across the limb
        weak = _dot(h, h) < 1e-12
        axis = np.where(np.abs(uac[0]) < 0.9, 0, 1)
        e = np.zeros_like(uac)
        e[axis, np.arange(uac.shape[1])] = 1.0
        h = np.where(weak, _cross(uac, e), h)
        n = np.where(straight, h, n)
        nn = _norm(n)
    n = n / np.maximum(nn, 1e-300)
    # Reachable distance, then the two interior angles by the law of cosines.
    d = np.clip(lat, np.abs(l1 - l2), l1 + l2)
    hip1 = np.arccos(np.clip((l1 * l1 + d * d - l2 * l2) / np.maximum(2.0 * l1 * d, 1e-300), -1.0, 1.0))
    knee1 = np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / np.maximum(2.0 * l1 * l2, 1e-300), -1.0, 1.0))
    # Angles by atan2 (exact near 0 and pi): hip between (c - a) and (b - a), knee between (a - b) and (c - b).
    hip0 = np.arctan2(_norm(_cross(ac, ab)), _dot(ac, ab))
    knee0 = np.arctan2(_norm(_cross(-ab, bc)), _dot(-ab, bc))
    # n = (c - a) x (b - a): a positive turn about n takes (b - a) away from
    # (c - a) (opens the hip angle, measured against the ankle's old line) and
    # opens the knee's interior angle; after both, the ankle lies on its old
    # line from the hip at distance d, so the swing is the one the target needs.
    q_hip = _qaxis(n, hip1 - hip0)
    q_knee = _qaxis(n, knee1 - knee0)
    q_kh = _qm(q_knee, q_hip)
    c1 = _qr(q_hip, ab) + _qr(q_kh, bc)          # the ankle after both turns, from the hip
    q_swing = _qbetween(c1, at)
    return _qm(q_swing, q_hip), _qm(q_swing, q_kh)


def solve_two_bone(a, b, c, t, normal=None):
    """``(qa, qb)`` world rotations ``(N, 4)`` putting ``c`` on ``t`` (module doc).

    a, b, c, t: ``(N, 3)`` world positions (hip, knee, ankle, target);
    normal: ``(N, 3)`` bend-plane normal used where the limb is straight
    (None: any normal perpendicular to the limb).
    """
    cm = [np.ascontiguousarray(np.asarray(x, np.float64).T) for x in (a, b, c, t)]
    nrm = None if normal is None else np.ascontiguousarray(np.asarray(normal, np.float64).T)
    qa, qb = solve_two_bone_cm(*cm, nrm)
    return qa.T, qb.T


def apply_chain_cm(la, lb, lc, wa, wb, wc, qa, qb, qc=None):
    """:func:`apply_chain` on component-major quaternions ``(4, N)``: the
    three joints' local and world rotations before the solve; returns the new
    ``(la, lb, lc)``."""
    la2 = _qm(la, _qm(_qc(wa), _qm(qa, wa)))
    lb2 = _qm(lb, _qm(_qc(wb), _qm(_qc(qa), _qm(qb, wb))))
    turn = _qc(qb) if qc is None else _qm(_qc(qb), qc)
    lc2 = _qm(lc, _qm(_qc(wc), _qm(turn, wc)))
    return la2, lb2, lc2


def apply_chain(local_rot, world_rot, chain, qa, qb, qc=None):
    """New local rotations ``(N, 4)`` of the chain's joints ``(A, B, C)``.

    local_rot / world_rot: ``(N, J, 4)`` the pose's local and world
    rotations before the solve; chain: ``(A, B, C)`` joint indices, ``B``
    below ``A`` and ``C`` below ``B`` (joints between keep their local
    rotations); qa, qb: :func:`solve_two_bone`'s rotations.  Returns
    ``(la, lb, lc)``: A turned by ``qa``, B by ``qb`` (given A's turn), C
    keeping its world rotation, or turned by the world rotation ``qc (N, 4)``
    about itself where given (a foot turned to put its toe down).  The
    parents' world rotations are read off ``world_rot`` (A's parent is not
    moved by the solve): ``L_A' = L_A inv(W_A) qa W_A``, ``L_B' = L_B inv(W_B)
    inv(qa) qb W_B``, ``L_C' = L_C inv(W_C) inv(qb) qc W_C``."""
    A, B, C = chain
    T = lambda x: np.ascontiguousarray(x.T)  # noqa: E731
    out = apply_chain_cm(T(local_rot[:, A]), T(local_rot[:, B]), T(local_rot[:, C]),
                         T(world_rot[:, A]), T(world_rot[:, B]), T(world_rot[:, C]),
                         T(qa), T(qb), None if qc is None else T(qc))
    return tuple(o.T for o in out)
