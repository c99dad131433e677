"""Joint limits: per-joint swing cones and twist ranges, derived, represented, applied.

A joint's local rotation ``q`` (absolute, wxyz) is read relative to a
reference rotation ``ref`` of that joint, ``d = ref* q``, and split by
swing-twist about the joint's *bone axis* ``b`` (a unit vector in the joint's
own frame: the direction to its child, :func:`bone_axes`):
``d = swing * twist``, ``twist`` a rotation by ``tau`` about ``b`` (applied
first), ``swing`` the shortest arc taking ``b`` to ``s = d b`` -- where the
bone points.  The two limits:

- **swing**: an elliptical cone of directions ``s`` about a centre ``c``:
  ``s`` is mapped into the plane tangent at ``c`` by the log map (angle from
  ``c`` along the great circle, ``p = angle * t``), ``p = (u, v)`` in the
  ellipse's principal axes ``(e1, e2)``; inside the *range* while
  ``(u/a)^2 + (v/b)^2 <= 1``.  A knee that bends in one plane gets a thin
  ellipse: it may flex as far as its clips do, barely sideways, and not
  backwards.
- **twist**: ``tau - tau_c`` (wrapped) in ``[lo, hi]``.

Each limit has a *range* (what the character's own clips use, or what a map
file gives) and a soft *margin* past it.  :func:`soft` leaves a value inside
the range exactly as it is and maps a value past it onto ``range + margin *
tanh(excess / margin)``: value and slope continue at the range's edge (C1),
and the result approaches ``range + margin`` asymptotically without reaching
it -- no snapping, however far the input goes.  The swing is compressed
along the ray from the centre (its direction kept), the twist on its own.
Rotations inside both ranges come back bit for bit.

:func:`derive_limits` reads the ranges from sample poses (the character's
own animations and its rest pose): ``ref`` is their quaternion mean, ``c``
the mean bone direction, the ellipse the principal axes of the samples'
tangent coordinates scaled to hold all of them; a joint whose samples reach
past what a cone can bound (``a + margin >= pi``) has no swing limit, one
whose twist spans a full turn no twist limit.  :func:`parse_limit_spec` makes
limits from a map file's ``limits`` entry (:mod:`morphplayer.io.mapfile`).
:meth:`JointLimits.apply` limits ``(F, J, 4)`` local rotations, vectorised
over frames and limited joints, and returns a :class:`LimitReport`.

Angles are radians here; the map file and the reports speak degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .quat import cross3, dot3, qbetween3, qconj, qmul, qnormalize, qrot3

__all__ = ["DEFAULT_MARGIN", "JointLimits", "LimitHit", "LimitReport", "bone_axes", "derive_limits",
           "soft", "limits_from_spec", "merge_limits", "moves", "target_limits", "limited_joints"]

#: Soft margin past a derived range, radians: about a knee's hyperextension.
DEFAULT_MARGIN = math.radians(10.0)
_TINY = 1e-9  # radians: the narrowest ellipse radius (a joint that never moves)


def soft(x, lo, hi, margin):
    """``x`` (any shape) kept inside ``[lo - margin, hi + margin]`` softly:
    unchanged inside ``[lo, hi]``, past an edge ``edge +- margin *
    tanh(excess / margin)`` (C1 at the edge, asymptotic to ``edge +- margin``).
    ``lo``/``hi``/``margin`` broadcast against ``x``; ``margin > 0``."""
    x = np.asarray(x, np.float64)
    over = x - hi
    under = lo - x
    out = np.where(over > 0.0, hi + margin * np.tanh(over / margin), x)
    return np.where(under > 0.0, lo - margin * np.tanh(under / margin), out)


def bone_axes(skel) -> np.ndarray:
    """``(J, 3)`` unit bone axis of each joint in its own frame: the normalised
    sum of the unit directions to its children (end sites for a leaf); the
    longest child where they cancel; zero rows where a joint has no child
    offset of any length (no axis, no limit)."""
    J = skel.num_joints
    parents = np.asarray(skel.parents)
    offs = [np.asarray(skel.offsets, np.float64)[1:], np.asarray(skel.end_offsets, np.float64).reshape(-1, 3)]
    par = [parents[1:], np.asarray(skel.end_parents, np.int64).reshape(-1)]
    off = np.concatenate(offs)
    par = np.concatenate(par)
    n = np.linalg.norm(off, axis=1)
    ok = n > 1e-9 * max(1.0, float(n.max(initial=0.0)))
    unit = np.where(ok[:, None], off / np.maximum(n, 1e-300)[:, None], 0.0)
    axes = np.zeros((J, 3))
    np.add.at(axes, par, unit)
    longest = np.zeros((J, 3))
    best = np.zeros(J)
    for k in np.argsort(n):  # build-time, once per skeleton: the longest child wins
        if ok[k] and n[k] >= best[par[k]]:
            best[par[k]] = n[k]
            longest[par[k]] = unit[k]
    an = np.linalg.norm(axes, axis=1)
    axes = np.where((an > 1e-6)[:, None], axes / np.maximum(an, 1e-300)[:, None], longest)
    return axes


# ------------------------------------------------------------------ representation
@dataclass(frozen=True)
class JointLimits:
    """Limits of K joints, found by name in whatever skeleton they are applied to.

    names ``(K,)``; ref ``(K, 4)`` reference rotations; axis ``(K, 3)`` unit
    bone axes (joint frame); centre ``(K, 3)`` swing cone centres (unit, in the
    same frame as ``axis``), e1 / e2 ``(K, 3)`` the ellipse's principal
    directions (tangent at the centre), radii ``(K, 2)`` the swing range's
    semi-axes (radians; ``swing`` False where the swing is free); twist_c
    ``(K,)`` the twist centre, twist_range ``(K, 2)`` ``[lo, hi]`` about it
    (``twist`` False where free); margin ``(K,)`` the soft margin (radians).
    """
    names: tuple
    ref: np.ndarray
    axis: np.ndarray
    centre: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    radii: np.ndarray
    swing: np.ndarray
    twist_c: np.ndarray
    twist_range: np.ndarray
    twist: np.ndarray
    margin: np.ndarray

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def select(self, keep) -> "JointLimits":
        """The limits of the joints where ``keep (K,)`` is True."""
        keep = np.asarray(keep, bool)
        return JointLimits(tuple(n for n, k in zip(self.names, keep) if k),
                           *(np.asarray(getattr(self, f))[keep] for f in _ARRAYS))

    def indices(self, skel) -> np.ndarray:
        """``(K,)`` index of each limited joint in ``skel`` (-1 where it has none)."""
        return np.array([skel.index.get(n, -1) for n in self.names], np.int64)

    # ---------------------------------------------------------------- measure
    def measure(self, q):
        """Where rotations ``q (F, K, 4)`` of the limited joints lie:
        ``(d, s, tau, uv)`` -- ``d (F, K, 4)`` relative to ``ref``, bone
        directions ``s (F, K, 3)``, twist about the centre ``tau (F, K)``
        (wrapped into ``(-pi, pi]``) and tangent coordinates ``uv (F, K, 2)``
        of ``s`` at the swing centre (radians along the great circle)."""
        d = qmul(qconj(self.ref)[None], q)
        b = self.axis[None]
        s = qrot3(d, b)
        tau = 2.0 * np.arctan2(dot3(d[..., 1:], b), d[..., 0])
        tau = _wrap(tau - self.twist_c[None])
        c = self.centre[None]
        cs = dot3(c, s)
        t = s - cs[..., None] * c
        tn = np.sqrt(dot3(t, t))
        ang = np.arctan2(tn, cs)  # not arccos: exact near the centre
        t = np.where((tn > 1e-15)[..., None], t / np.maximum(tn, 1e-300)[..., None], self.e1[None])
        uv = np.stack([ang * dot3(t, self.e1[None]), ang * dot3(t, self.e2[None])], axis=-1)
        return d, s, tau, uv

    def excess(self, q):
        """``(F, K)`` how far (radians) rotations ``q (F, K, 4)`` lie past each
        joint's range: the swing's distance from the ellipse (in the tangent
        plane), or the twist's past its interval, whichever is more; 0 inside."""
        _, _, tau, uv = self.measure(q)
        sw = np.where(self.swing[None], _swing_excess(uv, self.radii[None]), 0.0)
        lo, hi = self.twist_range[None, :, 0], self.twist_range[None, :, 1]
        tw = np.where(self.twist[None], np.maximum(np.maximum(tau - hi, lo - tau), 0.0), 0.0)
        return np.maximum(sw, tw)

    def inside(self, q, outer: bool = True, tol: float = 0.0) -> np.ndarray:
        """``(F, K)`` True where rotations ``q (F, K, 4)`` lie inside each joint's
        range (``outer=False``) or its range plus margin (``outer=True``, where
        :meth:`limit` keeps every rotation: the swing within ``margin`` of its
        ellipse, the twist of its interval), ``tol`` radians of slack."""
        _, _, tau, uv = self.measure(q)
        m = self.margin[None] if outer else 0.0
        if outer:
            sw = ~self.swing[None] | (_swing_excess(uv, self.radii[None]) <= m + tol)
        else:  # a negative tol asks for rotations inside by that much
            sw = ~self.swing[None] | (_ellipse_norm(uv, np.maximum(self.radii[None] + tol, 1e-100)) <= 1.0)
        lo = self.twist_range[None, :, 0] - m - tol
        hi = self.twist_range[None, :, 1] + m + tol
        tw = ~self.twist[None] | ((tau >= lo) & (tau <= hi))
        return sw & tw

    # ---------------------------------------------------------------- apply
    def limit(self, q, excess: bool = False):
        """Rotations ``q (F, K, 4)`` of the limited joints with both limits
        applied softly (module docstring); rows inside both ranges are
        returned unchanged, bit for bit.  ``excess``: return ``(q', excess (F, K))``
        (:meth:`excess` of ``q``, from the same measurements)."""
        q = np.asarray(q, np.float64)
        d, s, tau, uv = self.measure(q)
        m = self.margin[None]
        ex = None
        # swing: past the ellipse, move toward its nearest point, the distance
        # d mapped to margin * tanh(d / margin) (a convex range: C1 across its edge)
        sw_on = self.swing[None] & (_ellipse_norm(uv, self.radii[None]) > 1.0)
        uv2 = uv.copy()
        sw_ex = np.zeros(uv.shape[:-1])
        if sw_on.any():
            f, k = np.nonzero(sw_on)
            p = uv[f, k]
            pe, dist = _closest_on_ellipse(p, self.radii[k])
            sw_ex[f, k] = dist
            g = self.margin[k] * np.tanh(dist / self.margin[k]) / np.maximum(dist, 1e-300)
            uv2[f, k] = pe + (p - pe) * g[:, None]
        # twist: on its own interval
        lo, hi = self.twist_range[None, :, 0], self.twist_range[None, :, 1]
        tw_on = self.twist[None] & ((tau > hi) | (tau < lo))
        tau2 = np.where(tw_on, soft(tau, lo, hi, m), tau)
        changed = sw_on | tw_on
        if excess:
            ex = np.maximum(sw_ex, np.where(tw_on, np.maximum(tau - hi, lo - tau), 0.0))
        if not changed.any():
            return (q.copy(), ex) if excess else q.copy()
        # rebuild: s' by the exp map at the centre, swing' = arc b -> s'
        c = self.centre[None]
        ang2 = np.sqrt(dot2(uv2))
        t = (uv2[..., :1] * self.e1[None] + uv2[..., 1:] * self.e2[None]) / np.maximum(ang2, 1e-300)[..., None]
        s2 = np.where(sw_on[..., None], np.cos(ang2)[..., None] * c + np.sin(ang2)[..., None] * t, s)
        b = np.broadcast_to(self.axis[None], s.shape)
        swing = qbetween3(b, s2)
        tw_full = tau2 + self.twist_c[None]
        half = 0.5 * tw_full
        twist = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * b], axis=-1)
        q2 = qmul(self.ref[None], qmul(swing, twist))
        q2 = np.where((dot4(q2, q) < 0.0)[..., None], -q2, q2)  # keep the input's sign (slerp-friendly)
        out = np.where(changed[..., None], q2, q)
        return (out, ex) if excess else out

    def apply(self, skel, local_rot, names=None, chunk: int = 50_000):
        """``(limited (F, J, 4), report)`` for local rotations ``local_rot
        (F, J, 4)`` of skeleton ``skel``: each limited joint found in ``skel``
        (by name) limited, every other joint as it is.  ``names``: report the
        joints under these names (default ``skel.names``); ``chunk``: frames
        per pass (bounds the temporaries of long clips; the result is the same)."""
        lr = np.asarray(local_rot, np.float64)
        idx = self.indices(skel)
        have = idx >= 0
        sub = self if have.all() else self.select(have)
        idx = idx[have]
        out = lr.copy()
        if idx.size == 0:
            return out, LimitReport((), lr.shape[0])
        ex = np.empty((lr.shape[0], idx.size))
        for a in range(0, lr.shape[0], chunk):
            out[a:a + chunk, idx], ex[a:a + chunk] = sub.limit(lr[a:a + chunk, idx], excess=True)
        return out, LimitReport.from_excess(names or skel.names, idx, ex)


_ARRAYS = ("ref", "axis", "centre", "e1", "e2", "radii", "swing", "twist_c", "twist_range", "twist", "margin")


def dot2(uv):
    return uv[..., 0] * uv[..., 0] + uv[..., 1] * uv[..., 1]


def dot4(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3]


def _wrap(x):
    return np.mod(x + np.pi, 2.0 * np.pi) - np.pi


def _ellipse_norm(uv, radii):
    """``sqrt((u/a)^2 + (v/b)^2)`` of tangent coordinates ``uv (..., 2)``."""
    return np.sqrt((uv[..., 0] / radii[..., 0]) ** 2 + (uv[..., 1] / radii[..., 1]) ** 2)


def _swing_excess(uv, radii):
    """Distance (radians, in the tangent plane) of ``uv (..., 2)`` from the
    ellipse of semi-axes ``radii (..., 2)``; 0 inside."""
    uv, radii = np.broadcast_arrays(uv, radii)
    out = np.zeros(uv.shape[:-1])
    past = _ellipse_norm(uv, radii) > 1.0
    if past.any():
        out[past] = _closest_on_ellipse(uv[past], radii[past])[1]
    return out


def _closest_on_ellipse(p, radii, iters: int = 40):
    """Nearest points ``(M, 2)`` on the ellipses ``radii (M, 2)`` (semi-axes along
    the coordinates) to points ``p (M, 2)`` outside them, and the distances ``(M,)``.

    The nearest point is ``x_i = r_i^2 p_i / (t + r_i^2)`` where ``t > 0`` solves
    ``F(t) = sum (r_i p_i / (t + r_i^2))^2 - 1 = 0``; ``F`` is convex and
    decreasing, so Newton's method from below climbs to the root without
    overshooting, however thin the ellipse (a hinge's range is); it starts at
    ``max_i (r_i |p_i| - r_i^2)``, a lower bound (each term of ``F + 1`` is at
    most 1 at the root)."""
    r2 = radii * radii
    rp2 = (radii * p) ** 2
    t = np.maximum((np.abs(radii * p) - r2).max(axis=1), 0.0)
    for _ in range(iters):
        den = t[:, None] + r2
        F = (rp2 / (den * den)).sum(axis=1) - 1.0
        dF = -2.0 * (rp2 / (den * den * den)).sum(axis=1)
        t = t - np.where(F > 0.0, F / dF, 0.0)
    x = r2 * p / (t[:, None] + r2)
    return x, np.sqrt(dot2(p - x))


# ------------------------------------------------------------------ report
@dataclass(frozen=True)
class LimitHit:
    """One joint that went past its range: its name, how many frames, the
    first and last of them, and the most it went past (degrees)."""
    name: str
    frames: int
    first: int
    last: int
    degrees: float


@dataclass(frozen=True)
class LimitReport:
    """The joints that hit a limit (:class:`LimitHit`, most frames first) out
    of ``num_frames``; ``mask (F, J)`` (optional) which joint went past on which frame."""
    hits: tuple
    num_frames: int
    mask: np.ndarray | None = None

    @classmethod
    def from_excess(cls, names, idx, excess, tol: float = 1e-9):
        past = excess > tol
        F = excess.shape[0]
        mask = np.zeros((F, len(names)), bool)
        mask[:, idx] = past
        hits = []
        for k in np.nonzero(past.any(axis=0))[0]:
            fr = np.nonzero(past[:, k])[0]
            hits.append(LimitHit(names[idx[k]], int(fr.size), int(fr[0]), int(fr[-1]),
                                 float(np.degrees(excess[:, k].max()))))
        hits.sort(key=lambda h: (-h.degrees, -h.frames, h.name))
        return cls(tuple(hits), F, mask)

    def lines(self, most: int = 8) -> list:
        """Human-readable lines, one per joint (the ``most`` first, then a count)."""
        out = [f"{h.name}: {h.frames} of {self.num_frames} frames, {h.first}..{h.last}, "
               f"up to {h.degrees:.1f} deg past its range" for h in self.hits[:most]]
        if len(self.hits) > most:
            out.append(f"... and {len(self.hits) - most} more joints")
        return out


# ------------------------------------------------------------------ derive
def _perp(c):
    """``(K, 3)`` unit vectors perpendicular to unit ``c (K, 3)``."""
    pick = np.where((np.abs(c[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    e = cross3(c, pick)
    return e / np.linalg.norm(e, axis=1, keepdims=True)


def _quat_mean(q):
    """``(K, 4)`` sign-aligned mean of samples ``q (N, K, 4)`` (aligned to the
    first sample, then to the first mean), normalised."""
    a = q[0]
    for _ in range(2):
        sgn = np.where(dot4(q, a[None]) < 0.0, -1.0, 1.0)
        a = qnormalize((q * sgn[..., None]).sum(axis=0))
    return a


def limited_joints(skel) -> list:
    """Joints a limit applies to: those with a bone axis, below the pelvis
    (:func:`~.retarget.body_root`: it and the joints above it carry the
    figure's heading, which no joint limit bounds), and not an IK effector or
    pole (:mod:`.ik_rig`: their rotation is a goal in the world, not a joint's)."""
    from .ik_rig import find_ik_rig
    from .retarget import body_root
    axes = bone_axes(skel)
    r = body_root(skel)
    rig = find_ik_rig(skel)
    free = set(rig.effectors) | set(rig.poles)
    above = {r}
    j = r
    while j > 0:
        j = int(skel.parents[j])
        above.add(j)
    out = []
    for j in range(skel.num_joints):
        if j in above or j in free or not np.any(axes[j]):
            continue
        a = int(skel.parents[j])
        while a >= 0 and a not in free:  # a subtree of an effector follows it
            a = int(skel.parents[a])
        if a < 0:
            out.append(j)
    return out


def _tangent(centre, s, e1, e2):
    """Tangent coordinates ``(N, K, 2)`` at ``centre (K, 3)`` (log map, basis ``e1, e2``) of ``s (N, K, 3)``."""
    cs = dot3(centre[None], s)
    t = s - cs[..., None] * centre[None]
    tn = np.sqrt(dot3(t, t))
    ang = np.arctan2(tn, cs)
    t = t / np.maximum(tn, 1e-300)[..., None]
    return np.stack([ang * dot3(t, e1[None]), ang * dot3(t, e2[None])], axis=-1)


def _fit_ellipse(uv, iters: int = 60):
    """``(K, 2)`` semi-axes ``(a, b)`` of the ellipse on the given axes with the
    least ``a + b`` that holds every point ``uv (N, K, 2)`` (radians): with
    ``A = 1/a^2``, ``B = 1/b^2`` the constraints ``u^2 A + v^2 B <= 1`` are
    linear, ``B(A)`` (the largest the points allow) concave and ``a + b``
    convex in ``A``, so a golden-section search finds it.  Least area would
    not do: a knee's clips, flexion with a little sideways noise, fill a thin
    box, whose least-area ellipse is ``sqrt 2`` longer than the box -- a
    knee let bend that much further."""
    u2, v2 = uv[..., 0] ** 2, np.maximum(uv[..., 1] ** 2, 1e-300)
    umax2 = np.maximum(u2.max(axis=0), _TINY ** 2)   # (K,)

    def area_log(x):  # x = log(1 - t), A = t / umax2
        t = -np.expm1(x)
        A = t / umax2
        B = np.maximum((1.0 - u2 * A[None]) / v2, 0.0).min(axis=0)
        return -(1.0 / np.sqrt(A) + 1.0 / np.sqrt(np.maximum(B, 1e-300))), A, B  # -(a + b)

    lo = np.full(umax2.shape, -60.0)
    hi = np.full(umax2.shape, -1e-12)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = area_log(x1)[0], area_log(x2)[0]
    for _ in range(iters):
        right = f1 > f2              # unimodal: the maximum is left of x2
        hi = np.where(right, x2, hi)
        lo = np.where(right, lo, x1)
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = area_log(x1)[0], area_log(x2)[0]
    _, A, B = area_log(0.5 * (lo + hi))
    a = 1.0 / np.sqrt(A)
    b = np.where(B > 0.0, 1.0 / np.sqrt(np.maximum(B, 1e-300)), math.pi)
    r = np.stack([np.maximum(a, _TINY), np.clip(b, _TINY, math.pi)], axis=1)
    # rounding: grow until every point is strictly inside
    return r * np.maximum(_ellipse_norm(uv, r[None]).max(axis=0), 1.0)[:, None] * (1.0 + 1e-9)


def _principal(centre, s):
    """``(e1, e2, uv)``: the principal directions ``(K, 3)`` (major first) of
    directions ``s (N, K, 3)`` in the plane tangent at ``centre``, and their coordinates."""
    f1 = _perp(centre)
    f2 = cross3(centre, f1)
    P = _tangent(centre, s, f1, f2)
    _, vec = np.linalg.eigh(np.einsum("nki,nkj->kij", P, P))  # ascending: the last column is the major axis
    v1 = vec[:, :, 1]
    e1 = v1[:, :1] * f1 + v1[:, 1:] * f2
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = cross3(centre, e1)
    return e1, e2, _tangent(centre, s, e1, e2)


def derive_limits(skel, samples, margin: float = DEFAULT_MARGIN, joints=None) -> JointLimits:
    """Limits whose ranges hold every sample pose.

    skel: the skeleton (its bone axes, :func:`bone_axes`); samples: a list of
    ``(F_i, J, 4)`` local-rotation arrays of that skeleton (its clips; add its
    rest pose, ``skel.rest_rot[None]``, so unanimated joints stay where they
    are); margin: the soft margin past each range (radians); joints: indices
    to limit (default every joint but the root that has a bone axis)."""
    q = np.concatenate([np.asarray(s, np.float64).reshape(-1, skel.num_joints, 4) for s in samples])
    axes = bone_axes(skel)
    if joints is None:
        joints = limited_joints(skel)
    joints = np.asarray(joints, np.int64)
    K = joints.size
    q = q[:, joints]
    axis = axes[joints]
    ref = _quat_mean(q) if K else np.zeros((0, 4))
    d = qmul(qconj(ref)[None], q)
    s = qrot3(d, axis[None])
    mean = s.sum(axis=0)
    mn = np.linalg.norm(mean, axis=1)
    centre = np.where((mn > 1e-9)[:, None], mean / np.maximum(mn, 1e-300)[:, None], axis)
    # The ellipse: principal axes of the tangent coordinates, centred on the
    # middle of their extent (not the mean: a knee's clips sit mostly near
    # straight, and an ellipse about their mean would let it bend backwards).
    for _ in range(3):
        e1, e2, uv = _principal(centre, s)
        mid = 0.5 * (uv.max(axis=0) + uv.min(axis=0))          # (K, 2)
        dist = np.sqrt(dot2(mid))
        toward = (mid[:, :1] * e1 + mid[:, 1:] * e2) / np.maximum(dist, 1e-300)[:, None]
        centre = np.cos(dist)[:, None] * centre + np.sin(dist)[:, None] * toward
        centre /= np.linalg.norm(centre, axis=1, keepdims=True)
    e1, e2, uv = _principal(centre, s)
    radii = _fit_ellipse(uv)
    margins = np.full(K, float(margin))
    swing = radii.max(axis=1) + margins < math.pi - 1e-6
    # twist about the circular mean
    tau = 2.0 * np.arctan2(dot3(d[..., 1:], axis[None]), d[..., 0])
    tc = np.arctan2(np.sin(tau).sum(axis=0), np.cos(tau).sum(axis=0))
    dt = _wrap(tau - tc[None])
    tr = np.stack([dt.min(axis=0), dt.max(axis=0)], axis=1)
    tr = tr + np.array([-1.0, 1.0]) * (1e-12 + 1e-12 * np.abs(tr))
    twist = (tr[:, 1] - tr[:, 0]) + 2.0 * margins < 2.0 * math.pi - 1e-6
    names = tuple(skel.names[j] for j in joints)
    return JointLimits(names, ref, axis, centre, e1, e2, radii, swing, tc, tr, twist, margins)


def limits_from_spec(skel, spec: dict) -> JointLimits:
    """Limits given joint by joint (a map file's ``limits``, already checked by
    :mod:`morphplayer.io.mapfile`): ``{joint: {"swing": DEG, "axis": [x, y, z],
    "twist": [LO, HI], "soft": DEG}}`` -- the swing cone's half-angle about
    ``axis`` (a direction in the joint's own frame, the one its child offsets
    are in; default its rest bone direction), the twist range
    about the bone relative to the rest pose, and the soft margin past both
    (default :data:`DEFAULT_MARGIN`).  Measured from the joint's rest rotation.
    Joints not in ``skel`` are a ValueError naming them."""
    missing = [n for n in spec if n not in skel.index]
    if missing:
        raise ValueError(f"limits name joints the target lacks: {', '.join(repr(n) for n in missing[:4])}")
    axes = bone_axes(skel)
    rows = []
    for name, e in spec.items():
        j = skel.index[name]
        b = axes[j]
        if not np.any(b):
            raise ValueError(f"limits: joint {name!r} has no bone (no child), so no swing or twist axis")
        c = np.asarray(e.get("axis", b), np.float64)
        c = c / np.linalg.norm(c)
        sw = e.get("swing")
        if sw is None:
            rad, has_sw = (math.pi, math.pi), False
        else:
            rad, has_sw = (max(math.radians(sw), _TINY),) * 2, True
        tw = e.get("twist")
        lo, hi = (-math.pi, math.pi) if tw is None else (math.radians(tw[0]), math.radians(tw[1]))
        m = math.radians(e.get("soft", math.degrees(DEFAULT_MARGIN)))
        e1 = cross3(c, b)
        if np.linalg.norm(e1) < 1e-9:
            e1 = _perp(c[None])[0]
        e1 = e1 / np.linalg.norm(e1)
        rows.append((name, skel.rest_rot[j], b, c, e1, cross3(c, e1), rad, has_sw, 0.0, (lo, hi),
                     tw is not None, max(m, 1e-6)))
    cols = list(zip(*rows)) if rows else [()] * 12
    shapes = (None, (-1, 4), (-1, 3), (-1, 3), (-1, 3), (-1, 3), (-1, 2), None, (-1,), (-1, 2), None, (-1,))
    arr = [np.asarray(c, bool) if sh is None else np.asarray(c, np.float64).reshape(sh)
           for c, sh in zip(cols, shapes)]
    return JointLimits(tuple(cols[0]), *arr[1:])


def moves(local_rot, tol: float = 1e-6) -> bool:
    """True when a clip ``(F, J, 4)`` turns some joint by more than ``tol`` radians from its first frame."""
    lr = np.asarray(local_rot)
    if lr.shape[0] < 2:
        return False
    return bool((1.0 - np.abs(dot4(lr[1:], lr[:1]))).max() > 0.125 * tol * tol)  # 1 - cos(x/2) ~ x^2/8


def target_limits(skel, clips, spec=None, margin: float = DEFAULT_MARGIN) -> JointLimits | None:
    """The limits a target is known to have, or None: derived from its own
    clips that move (``clips``: ``(F_i, J, 4)`` local rotations on ``skel``,
    with its rest pose, so joints its clips leave alone stay put), each joint
    a map file's ``spec`` gives (:func:`limits_from_spec`) replaced by that."""
    moving = [np.asarray(c) for c in clips if moves(c)]
    derived = derive_limits(skel, moving + [skel.rest_rot[None]], margin) if moving else None
    given = limits_from_spec(skel, spec) if spec else None
    return merge_limits(derived, given)


def merge_limits(base: JointLimits | None, over: JointLimits | None) -> JointLimits | None:
    """``base`` with every joint ``over`` names replaced by ``over``'s limits."""
    if base is None or base.num_joints == 0:
        return over
    if over is None or over.num_joints == 0:
        return base
    keep = np.array([n not in set(over.names) for n in base.names], bool)
    b = base.select(keep)
    return JointLimits(b.names + over.names,
                       *(np.concatenate([getattr(b, f), getattr(over, f)]) for f in _ARRAYS))
