"""Joint limits: per-joint swing cones and twist ranges, represented and applied.

A joint's local rotation ``q`` (absolute, wxyz) is read relative to a
reference rotation ``ref`` of that joint, ``d = ref* q``, and split by
swing-twist about the joint's *bone axis* ``b`` (a unit vector in the joint's
own frame: the direction to its child, :func:`bone_axes`):
``d = swing * twist``, ``twist`` a rotation by ``tau`` about ``b`` (applied
first), ``swing`` the shortest arc taking ``b`` to ``s = d b`` -- where the
bone points.  The two limits:

- **swing**: an elliptical cone of directions ``s`` about a centre ``c``:
  ``s`` is projected stereographically from ``-c`` onto the plane at ``c``,
  ``z = (s.e1, s.e2) / (1 + s.c)`` in the ellipse's principal axes
  ``(e1, e2)`` (``|z| = tan(angle from c / 2)``: conformal, and no
  trigonometry per frame); inside the *range* while ``(z1/a)^2 + (z2/b)^2 <=
  1``.  A knee that bends in one plane gets a thin ellipse: it may flex as
  far as its clips do, barely sideways, and not backwards.
- **twist**: ``tau`` about the twist centre ``tau_c`` in ``[lo, hi]``.

Each limit has a *range* (what the character's own clips use, or what a map
file gives) and a soft *margin* past it.  :func:`soft` leaves a value inside
the range exactly as it is and maps a value past it onto ``range + margin *
tanh(excess / margin)``: value and slope continue at the range's edge (C1),
and the result approaches ``range + margin`` asymptotically -- no snapping,
however far the input goes.  A swing past its ellipse moves along the normal
from the ellipse's nearest point (a convex range: C1 across its edge), its
angle from that point's direction softened so; the twist on its own.
Rotations inside both ranges come back bit for bit.

Ranges come from :mod:`.joint_limits_derive` (a character's own clips, or a
map file's ``limits``).  :meth:`JointLimits.apply` limits ``(F, J, 4)`` local
rotations, vectorised over frames and limited joints (only the cells past a
range are rebuilt), and returns a :class:`LimitReport`.

Angles are radians here; the map file and the reports speak degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .quat import qbetween3, qconj, qleft_mat, qmul, qrot3, quat_to_mat3

__all__ = ["DEFAULT_MARGIN", "JointLimits", "LimitHit", "LimitReport", "bone_axes", "soft", "measure_parts", "ellipse_norm",
           "ARRAY_FIELDS"]

#: Soft margin past a derived range, radians: about a knee's hyperextension.
DEFAULT_MARGIN = math.radians(10.0)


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
    semi-axes in stereographic units (``tan(angle / 2)``; ``swing`` False
    where the swing is free); twist_c ``(K,)`` the twist centre (radians),
    twist_range ``(K, 2)`` ``[lo, hi]`` about it (``twist`` False where free);
    margin ``(K,)`` the soft margin (radians).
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
                           *(np.asarray(getattr(self, f))[keep] for f in ARRAY_FIELDS))

    def indices(self, skel) -> np.ndarray:
        """``(K,)`` index of each limited joint in ``skel`` (-1 where it has none)."""
        return np.array([skel.index.get(n, -1) for n in self.names], np.int64)

    # ---------------------------------------------------------------- measure
    def measure(self, q):
        """Where rotations ``q (F, K, 4)`` of the limited joints lie:
        ``(s, tau, z)`` -- bone directions ``s (F, K, 3)``, the twist about the
        twist centre ``tau (F, K)`` (radians in ``(-pi, pi]``) and the
        stereographic coordinates ``z (F, K, 2)`` of ``s`` about the swing
        centre, in the ellipse's axes (module docstring)."""
        m = measure_parts(q, self.ref, self.axis, self.centre, self.e1, self.e2, self.twist_c, directions=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = 2.0 * np.arctan(m.tb / m.tw)
        tau = np.where(np.isnan(tau), 0.0, tau)
        return np.stack([m.sx, m.sy, m.sz], axis=-1), tau, np.stack([m.z1, m.z2], axis=-1)

    def _past(self, m):
        """``(swing past (F, K), twist past (F, K))`` from :func:`measure_parts`'s parts (no trigonometry)."""
        sw = self.swing & ((m.z1 / self.radii[:, 0]) ** 2 + (m.z2 / self.radii[:, 1]) ** 2 > 1.0)
        # tau > hi  <=>  tan(tau / 2) > tan(hi / 2), on the half-turns of the double cover
        lo, hi = self.twist_range[:, 0], self.twist_range[:, 1]
        tlo = np.where(lo <= -np.pi, -np.inf, np.tan(0.5 * np.maximum(lo, -np.pi)))  # an edge at a half
        thi = np.where(hi >= np.pi, np.inf, np.tan(0.5 * np.minimum(hi, np.pi)))    # turn bounds nothing
        with np.errstate(divide="ignore", invalid="ignore"):
            t = m.tb / m.tw
        tw = self.twist & ((t > thi) | (t < tlo))
        return sw, tw

    def excess(self, q):
        """``(F, K)`` how far (radians) rotations ``q (F, K, 4)`` lie past each
        joint's range: the swing's angle from the direction of the ellipse's
        nearest point (nearest in the projection), or the twist's past its
        interval, whichever is more; 0 inside."""
        return self.limit(q, excess=True)[1]

    def inside(self, q, outer: bool = True, tol: float = 0.0) -> np.ndarray:
        """``(F, K)`` True where rotations ``q (F, K, 4)`` lie inside each joint's
        range (``outer=False``) or its range plus margin (``outer=True``, where
        :meth:`limit` keeps every rotation: the swing within ``margin`` of its
        ellipse, the twist of its interval), ``tol`` radians of slack (a
        negative one asks for rotations inside by that much)."""
        if outer:
            return self.excess(q) <= self.margin[None] + tol
        _, tau, z = self.measure(q)
        r = np.maximum(self.radii[None] + 0.5 * tol, 1e-100)
        sw = ~self.swing[None] | (ellipse_norm(z, r) <= 1.0)
        lo = self.twist_range[None, :, 0] - tol
        hi = self.twist_range[None, :, 1] + tol
        return sw & (~self.twist[None] | ((tau >= lo) & (tau <= hi)))

    # ---------------------------------------------------------------- apply
    def limit(self, q, excess: bool = False):
        """Rotations ``q (F, K, 4)`` of the limited joints with both limits
        applied softly (module docstring); cells inside both ranges are
        returned unchanged, bit for bit.  ``excess``: return ``(q', excess (F, K))``
        (:meth:`excess` of ``q``, from the same measurements)."""
        q = np.asarray(q, np.float64)
        F, K = q.shape[:2]
        m = measure_parts(q, self.ref, self.axis, self.centre, self.e1, self.e2, self.twist_c)
        sw_on, tw_on = self._past(m)
        changed = sw_on | tw_on
        ex = np.zeros((F, K)) if excess else None
        out = q.copy()
        if not changed.any():
            return (out, ex) if excess else out
        # Only the cells past a range are rebuilt, joint by joint in one flat
        # run (joint-major: per-joint constants by np.repeat, not a gather).
        ch = changed.T                                     # (K, F)
        counts = ch.sum(axis=1)
        cell = np.flatnonzero(ch)                          # k * F + f
        f = cell % F
        flat = f * K + cell // F                           # index into (F, K) arrays
        # per-joint constants, one contiguous row per component and a column per cell
        T = np.repeat(self._table().T, counts, axis=1)
        sw, tw = sw_on.ravel()[flat], tw_on.ravel()[flat]
        mg = T[_C["margin"]]
        z1, z2 = m.z1.ravel()[flat], m.z2.ravel()[flat]
        exc = np.zeros(flat.size)
        if sw.any():
            # past its ellipse the swing moves along the normal from the nearest
            # point pe; its angle d from pe's direction becomes
            # margin * tanh(d / margin): C1 at the edge, never past the margin
            i = np.flatnonzero(sw)
            pu, pv = z1[i], z2[i]
            eu, ev, dist = _closest_on_ellipse(pu, pv, T[_C["ra"]][i], T[_C["rb_"]][i])
            P = eu * eu + ev * ev
            d = _stereo_angle(dist, pu * pu + pv * pv, P)
            mi = mg[i]
            c2 = np.sin(0.5 * mi * np.tanh(d / mi))
            k = 1.0 / np.maximum(dist, 1e-300)
            nu, nv = (pu - eu) * k, (pv - ev) * k
            t = _stereo_step(c2 * c2 * (1.0 + P), eu * nu + ev * nv, P)
            z1[i], z2[i] = eu + nu * t, ev + nv * t
            exc[i] = d
        # the twist's half-angle (cos, sin) about its centre: as it is, or softened
        hw, hb = m.tw.ravel()[flat], m.tb.ravel()[flat]
        hn = np.sqrt(hw * hw + hb * hb)
        k = np.where(hw < 0.0, -1.0, 1.0) / np.maximum(hn, 1e-300)  # tau in (-pi, pi]: the w >= 0 cover
        hc, hs = np.where(hn > 0.0, hw * k, 1.0), hb * k
        if tw.any():
            j = np.flatnonzero(tw)
            lo, hi = T[_C["lo"]][j], T[_C["hi"]][j]
            with np.errstate(divide="ignore", invalid="ignore"):
                t0 = 2.0 * np.arctan(hb[j] / hw[j])          # as measure() has it
            t0 = np.where(np.isnan(t0), 0.0, t0)
            t2 = soft(t0, lo, hi, mg[j])
            hc[j], hs[j] = np.cos(0.5 * t2), np.sin(0.5 * t2)
            exc[j] = np.maximum(exc[j], np.maximum(t0 - hi, lo - t0))
        # and the centre's half-angle added back
        cc, cs_ = T[_C["cc"]], T[_C["cs"]]
        hc, hs = hc * cc - hs * cs_, hs * cc + hc * cs_
        # rebuild q' = ref * arc(b, s') * twist' as arc(R b, R s') * (ref * twist'),
        # R = ref's rotation: the basis, the bone and ref * (0, b) are per-joint constants
        zz = z1 * z1 + z2 * z2
        inv = 1.0 / (1.0 + zz)
        a0, a1, a2 = (1.0 - zz) * inv, 2.0 * inv * z1, 2.0 * inv * z2
        rc, r1, r2, rb = T[_C["rc"]], T[_C["r1"]], T[_C["r2"]], T[_C["rb"]]
        sx = a0 * rc[0] + a1 * r1[0] + a2 * r2[0]
        sy = a0 * rc[1] + a1 * r1[1] + a2 * r2[1]
        sz = a0 * rc[2] + a1 * r1[2] + a2 * r2[2]
        # the arc R b -> s': (1 + b.s, b x s) normalised
        aw = 1.0 + rb[0] * sx + rb[1] * sy + rb[2] * sz
        ax = rb[1] * sz - rb[2] * sy
        ay = rb[2] * sx - rb[0] * sz
        az = rb[0] * sy - rb[1] * sx
        an = np.sqrt(aw * aw + ax * ax + ay * ay + az * az)
        opposite = aw < 1e-9
        if opposite.any():  # a half turn: the general routine picks its axis
            o = np.flatnonzero(opposite)
            h = qbetween3(rb[:, o].T, np.stack([sx[o], sy[o], sz[o]], axis=-1))
            aw[o], ax[o], ay[o], az[o] = h.T
            an[o] = 1.0
        ia = 1.0 / np.maximum(an, 1e-300)
        aw, ax, ay, az = aw * ia, ax * ia, ay * ia, az * ia
        ref, refb = T[_C["ref"]], T[_C["refb"]]
        bw, bx, by, bz = (hc * ref[c] + hs * refb[c] for c in range(4))
        q2 = np.stack([aw * bw - ax * bx - ay * by - az * bz,
                       aw * bx + ax * bw + ay * bz - az * by,
                       aw * by - ax * bz + ay * bw + az * bx,
                       aw * bz + ax * by - ay * bx + az * bw], axis=-1)
        qf = q.reshape(-1, 4)
        q0 = qf[flat]
        outf = out.reshape(-1, 4)
        outf[flat] = np.where((dot4(q2, q0) < 0.0)[:, None], -q2, q2)  # the input's sign (slerp-friendly)
        if excess:
            ex.reshape(-1)[flat] = exc
        return (out, ex) if excess else out

    def _table(self) -> np.ndarray:
        """``(K, 27)`` the per-joint constants :meth:`limit` repeats per cell (columns :data:`_C`)."""
        t = self.__dict__.get("_tab")
        if t is None:
            ref = self.ref
            b4 = np.concatenate([np.zeros((len(ref), 1)), self.axis], axis=1)
            t = np.concatenate([ref, qmul(ref, b4), qrot3(ref, self.axis), qrot3(ref, self.centre),
                                qrot3(ref, self.e1), qrot3(ref, self.e2), self.radii, self.twist_range,
                                np.stack([np.cos(0.5 * self.twist_c), np.sin(0.5 * self.twist_c)], axis=1),
                                self.margin[:, None]], axis=1)
            object.__setattr__(self, "_tab", t)  # frozen dataclass: a cache, not state
        return t

    def apply(self, skel, local_rot, names=None, chunk: int | None = None):
        """``(limited (F, J, 4), report)`` for local rotations ``local_rot
        (F, J, 4)`` of skeleton ``skel``: each limited joint found in ``skel``
        (by name) limited, every other joint as it is.  ``names``: report the
        joints under these names (default ``skel.names``); ``chunk``: frames
        per pass (default: about 8k (frame, joint) cells, so that the many
        temporaries stay in cache -- twice as fast as one pass on a long clip;
        the result is the same)."""
        lr = np.asarray(local_rot, np.float64)
        idx = self.indices(skel)
        have = idx >= 0
        sub = self if have.all() else self.select(have)
        idx = idx[have]
        out = lr.copy()
        if idx.size == 0:
            return out, LimitReport((), lr.shape[0])
        ex = np.empty((lr.shape[0], idx.size))
        chunk = chunk or max(64, 8192 // idx.size)
        for a in range(0, lr.shape[0], chunk):
            out[a:a + chunk, idx], ex[a:a + chunk] = sub.limit(lr[a:a + chunk, idx], excess=True)
        return out, LimitReport.from_excess(names or skel.names, idx, ex)


#: rows of ``JointLimits._table().T``: ref, ref * (0, b), and ref's rotation of
#: the bone, centre, e1, e2 (each a slice), then single rows
_C = {"ref": slice(0, 4), "refb": slice(4, 8), "rb": slice(8, 11), "rc": slice(11, 14), "r1": slice(14, 17),
      "r2": slice(17, 20), "ra": 20, "rb_": 21, "lo": 22, "hi": 23, "cc": 24, "cs": 25, "margin": 26}
ARRAY_FIELDS = ("ref", "axis", "centre", "e1", "e2", "radii", "swing", "twist_c", "twist_range", "twist", "margin")


class _Parts:
    """:func:`measure_parts`'s results, each ``(F, K)``."""
    __slots__ = ("sx", "sy", "sz", "z1", "z2", "tw", "tb")


def measure_parts(q, ref, axis, centre, e1, e2, twist_c, directions: bool = False) -> _Parts:
    """Where ``q (F, K, 4)`` lies for per-joint parameters ``(K, ...)``, by
    component on contiguous ``(F, K)`` rows and without trigonometry (what
    keeps long clips cheap).  With ``d = ref* q``: the bone direction
    ``s = d b = ref* (q b q*) ref``, whose stereographic coordinates about the
    centre, ``z = (s.e1, s.e2) / (1 + s.c)`` (``|z| = tan(angle / 2)``), are
    those of ``w = q b q*`` against the basis turned by ``ref``; and the twist
    relative to ``twist_c`` as the half-angle pair ``(tw, tb)``, linear in
    ``q``: ``tau = 2 atan(tb / tw)`` (either sign of ``q``, the same ``tau``).
    ``directions``: fill ``sx, sy, sz`` too."""
    qw, qx, qy, qz = np.ascontiguousarray(np.moveaxis(np.asarray(q, np.float64), -1, 0))
    bx, by, bz = axis[:, 0], axis[:, 1], axis[:, 2]
    # w = q b q*: b + 2 qw (u x b) + 2 u x (u x b)
    tx = 2.0 * (qy * bz - qz * by)
    ty = 2.0 * (qz * bx - qx * bz)
    tz = 2.0 * (qx * by - qy * bx)
    wx = bx + qw * tx + (qy * tz - qz * ty)
    wy = by + qw * ty + (qz * tx - qx * tz)
    wz = bz + qw * tz + (qx * ty - qy * tx)
    rc, r1, r2 = (qrot3(ref, v) for v in (centre, e1, e2))  # the basis in the parent-side frame
    p = _Parts()
    den = 1.0 + wx * rc[:, 0] + wy * rc[:, 1] + wz * rc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 1.0 / den
    p.z1 = (wx * r1[:, 0] + wy * r1[:, 1] + wz * r1[:, 2]) * k
    p.z2 = (wx * r2[:, 0] + wy * r2[:, 1] + wz * r2[:, 2]) * k
    # twist of d about b: (d_w, d_v . b), both linear in q, turned back by twist_c / 2
    g = ref                                                     # d_w = ref . q
    L = qleft_mat(qconj(ref))                                   # d = L q
    h = np.einsum("kij,ki->kj", L[:, 1:], axis)                 # d_v . b = h . q
    ch, sh = np.cos(0.5 * twist_c)[:, None], np.sin(0.5 * twist_c)[:, None]
    u, v = ch * g + sh * h, ch * h - sh * g
    p.tw = u[:, 0] * qw + u[:, 1] * qx + u[:, 2] * qy + u[:, 3] * qz
    p.tb = v[:, 0] * qw + v[:, 1] * qx + v[:, 2] * qy + v[:, 3] * qz
    if directions:
        rt = qconj(ref)
        m = quat_to_mat3(rt)                                    # s = R(ref*) w
        p.sx = m[:, 0, 0] * wx + m[:, 0, 1] * wy + m[:, 0, 2] * wz
        p.sy = m[:, 1, 0] * wx + m[:, 1, 1] * wy + m[:, 1, 2] * wz
        p.sz = m[:, 2, 0] * wx + m[:, 2, 1] * wy + m[:, 2, 2] * wz
    return p


def _stereo_angle(dist, pp, qq):
    """Angles (radians) between the directions of stereographic points ``p``
    and ``q`` a distance ``dist`` apart (``pp = |p|^2``, ``qq = |q|^2``): the
    chord between them is ``2 dist / sqrt((1 + pp) (1 + qq))``."""
    half_chord = dist / np.sqrt((1.0 + pp) * (1.0 + qq))
    return 2.0 * np.arcsin(np.minimum(half_chord, 1.0))


def _stereo_step(k, h, P):
    """The distance ``t >= 0`` along a unit direction ``n`` from a stereographic
    point ``e`` (``P = |e|^2``, ``h = e.n``) at which the direction is an angle
    ``a`` from ``e``'s, given ``k = sin(a/2)^2 (1 + P)`` (< 1): the positive
    root of ``t^2 (1 - k) - 2 k h t - k (1 + P) = 0`` (:func:`_stereo_angle` inverted)."""
    return (k * h + np.sqrt(k * k * h * h + (1.0 - k) * k * (1.0 + P))) / (1.0 - k)


def dot2(uv):
    return uv[..., 0] * uv[..., 0] + uv[..., 1] * uv[..., 1]


def dot4(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3]


def _wrap(x):
    return np.mod(x + np.pi, 2.0 * np.pi) - np.pi


def ellipse_norm(uv, radii):
    """``sqrt((u/a)^2 + (v/b)^2)`` of coordinates ``uv (..., 2)``."""
    return np.sqrt((uv[..., 0] / radii[..., 0]) ** 2 + (uv[..., 1] / radii[..., 1]) ** 2)


def _closest_on_ellipse(pu, pv, ra, rb, iters: int = 40):
    """Nearest points ``(xu, xv)`` on the ellipses of semi-axes ``ra, rb`` (along
    the coordinates) to points ``(pu, pv)`` outside them, and the distances;
    all ``(M,)``.

    The nearest point is ``x_i = r_i^2 p_i / (t + r_i^2)`` where ``t > 0`` solves
    ``S(t) = sum (r_i p_i / (t + r_i^2))^2 = 1``.  Newton's method runs on
    ``phi = S^(-1/2) - 1``, which is linear in ``t`` for a circle and for a
    hinge's thin ellipse (one term), so a step or two does; it starts at
    ``max_i (r_i |p_i| - r_i^2)``, a lower bound (each term of ``S`` is at
    most 1 at the root).  A step that would overshoot (``S < 1``) is replaced
    by Newton's on ``S - 1``, convex and decreasing, which climbs to the root
    from below without overshooting; points stop once a step moves ``t`` by
    no more than rounding."""
    a2, b2 = ra * ra, rb * rb
    A, B = (ra * pu) ** 2, (rb * pv) ** 2
    t = np.maximum(np.maximum(np.abs(ra * pu) - a2, np.abs(rb * pv) - b2), 0.0)
    act = np.arange(t.size)          # the points still moving (compacted every other step)
    ta, a2a, b2a, Aa, Ba = t, a2, b2, A, B
    for it in range(iters):
        da, db = ta + a2a, ta + b2a
        ia, ib = Aa / (da * da), Ba / (db * db)
        S = ia + ib
        dS = 2.0 * (ia / da + ib / db)                     # -S'
        tn = ta + 2.0 * S * (np.sqrt(S) - 1.0) / dS          # t - phi / phi'
        dan, dbn = tn + a2a, tn + b2a
        over = Aa / (dan * dan) + Ba / (dbn * dbn) < 1.0
        tn = np.where(over, ta + np.maximum(S - 1.0, 0.0) / dS, tn)
        step = tn - ta
        ta = tn
        if it % 2 == 1:
            t[act] = ta
            keep = np.abs(step) > 1e-15 * (ta + a2a + b2a)
            if not keep.any():
                break
            act, ta, a2a, b2a, Aa, Ba = act[keep], ta[keep], a2a[keep], b2a[keep], Aa[keep], Ba[keep]
    else:
        t[act] = ta
    xu, xv = a2 * pu / (t + a2), b2 * pv / (t + b2)
    du, dv = pu - xu, pv - xv
    return xu, xv, np.sqrt(du * du + dv * dv)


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


