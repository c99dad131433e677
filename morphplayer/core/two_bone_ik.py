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

from .quat import cross3, dot3, qbetween3, qconj, qfrom_axis_angle, qmul, qrot3

__all__ = ["solve_two_bone", "apply_chain"]


def _unit(v, eps=1e-300):
    n = np.sqrt(dot3(v, v))
    return v / np.maximum(n, eps)[..., None], n


def _angle(u, v):
    """Angle ``(N,)`` between unit vectors (atan2: exact near 0 and pi)."""
    return np.arctan2(np.sqrt(dot3(cross3(u, v), cross3(u, v))), dot3(u, v))


def solve_two_bone(a, b, c, t, normal=None):
    """``(qa, qb)`` world rotations ``(N, 4)`` putting ``c`` on ``t`` (module doc).

    a, b, c, t: ``(N, 3)`` world positions (hip, knee, ankle, target);
    normal: ``(N, 3)`` bend-plane normal used where the limb is straight
    (None: any normal perpendicular to the limb).
    """
    a, b, c, t = (np.asarray(x, np.float64) for x in (a, b, c, t))
    uab, l1 = _unit(b - a)
    ubc, l2 = _unit(c - b)
    uac, lac = _unit(c - a)
    uat, lat = _unit(t - a)
    # The bend plane's normal: the limb's own, else the hint, else any.
    n = cross3(c - a, b - a)
    nn = np.sqrt(dot3(n, n))
    straight = nn <= 1e-9 * np.maximum(l1 * l2, 1e-300)
    if np.any(straight):
        hint = np.broadcast_to(np.array([0.0, 0.0, 1.0]) if normal is None else normal, n.shape)
        # The hint's component across the limb; a hint along the limb falls back on a coordinate axis.
        h = hint - dot3(hint, uac)[..., None] * uac
        weak = dot3(h, h) < 1e-12
        alt = cross3(uac, np.where(np.abs(uac[..., :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]))
        h = np.where(weak[..., None], alt, h)
        n = np.where(straight[..., None], h, n)
    n, _ = _unit(n)
    # Reachable distance, then the two interior angles by the law of cosines.
    d = np.clip(lat, np.abs(l1 - l2), l1 + l2)
    den1 = np.maximum(2.0 * l1 * d, 1e-300)
    den2 = np.maximum(2.0 * l1 * l2, 1e-300)
    hip1 = np.arccos(np.clip((l1 * l1 + d * d - l2 * l2) / den1, -1.0, 1.0))
    knee1 = np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / den2, -1.0, 1.0))
    hip0 = _angle(uac, uab)
    knee0 = _angle(-uab, ubc)
    # n = (c - a) x (b - a): a positive turn about n takes (b - a) away from
    # (c - a) (opens the hip angle, measured against the ankle's old line) and
    # opens the knee's interior angle; after both, the ankle lies on its old
    # line from the hip at distance d, so the swing is the one the target needs.
    q_hip = qfrom_axis_angle(n, hip1 - hip0)
    q_knee = qfrom_axis_angle(n, knee1 - knee0)
    # Where the ankle is after both turns, then the swing onto the target.
    b1 = a + qrot3(q_hip, b - a)
    c1 = b1 + qrot3(qmul(q_knee, q_hip), c - b)
    q_swing = qbetween3(c1 - a, t - a)
    qa = qmul(q_swing, q_hip)
    qb = qmul(q_swing, qmul(q_knee, q_hip))
    return qa, qb


def apply_chain(local_rot, world_rot, chain, qa, qb, qc=None):
    """New local rotations ``(N, 4)`` of the chain's joints ``(A, B, C)``.

    local_rot / world_rot: ``(N, J, 4)`` the pose's local and world
    rotations before the solve; chain: ``(A, B, C)`` joint indices, ``B``
    below ``A`` and ``C`` below ``B`` (joints between keep their local
    rotations); qa, qb: :func:`solve_two_bone`'s rotations.  Returns
    ``(la, lb, lc)``: A turned by ``qa``, B by ``qb`` (given A's turn), C
    keeping its world rotation, or turned by the world rotation ``qc (N, 4)``
    about itself where given (a foot turned to put its toe down).  The parents' world rotations are read off
    ``world_rot`` (A's parent is not moved by the solve)."""
    A, B, C = chain
    la = qmul(qconj(world_rot[:, A]), qmul(qa, world_rot[:, A]))
    la = qmul(local_rot[:, A], la)  # L_A' = inv(W_pA) qa W_A = L_A inv(W_A) qa W_A
    wb = world_rot[:, B]
    lb = qmul(local_rot[:, B], qmul(qconj(wb), qmul(qconj(qa), qmul(qb, wb))))
    wc = world_rot[:, C]
    turn = qconj(qb) if qc is None else qmul(qconj(qb), qc)
    lc = qmul(local_rot[:, C], qmul(qconj(wc), qmul(turn, wc)))
    return la, lb, lc
