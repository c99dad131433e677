"""Inertialization: the second transition (Bollo 2016, "Inertialization:
High-Performance Animation Transitions in Gears of War", GDC 2018).

Where the crossfade (:mod:`.morph`) samples both clips through the window and
blends them, inertialization switches to B at once when the window opens and
carries the *offset* between where A was and where B is, decaying it to zero
over the window.  Per meta joint (:mod:`.meta_skeleton`), in meta frames:

- rotation: ``q_off = L_A conj(L_B)`` at the switch, as an angle ``x`` about
  a fixed axis; the pose is ``exp(x(u) axis) L_B(t)``;
- bone: its length offset ``len_A - len_B`` (a scalar) and its direction
  offset (the shortest rotation from B's direction onto A's, an angle about a
  fixed axis); a bone on one side only keeps the other side's direction and
  grows from / shrinks to nothing, as in the crossfade;
- root: the position offset ``p_A - p_B`` (B re-aligned, :meth:`MorphRig.realign`),
  a length along a fixed direction.

Each offset magnitude ``x0 >= 0`` decays by Bollo's quintic ``x(u)``,
``u`` the time since the switch: ``x(0) = x0``, ``x'(0) = v0``, and
``x = x' = x'' = 0`` at ``u = T``.  ``v0`` is the offset's rate along its
axis over A's last frame before the switch (``(x0 - x_-1) / h``, ``x_-1``
the previous offset's twist about the same axis, ``h = 1 / A's fps``), with
the method's clamps against overshoot: ``v0 > 0`` (moving away) becomes 0;
``T = min(T, -5 x0 / v0)``; ``a0 = max(0, (-8 v0 T - 20 x0) / T^2)``.  Then
``0 <= x(u) <= x0``: no offset grows past its value at the switch, and none
changes sign.  Where the clamps do not act, the output's velocity at the
switch is A's; the offset's velocity across its axis (and away from zero) is
dropped, as the method does.

Ends: at the switch the pose is A's (to rounding); from ``u = L`` (the
window's length, the plan's) on it is B's exactly -- the crossfade's own
evaluation at ``w = 1``, so the two blends agree outside the window bit for
bit.  The figure's scale and dissolve (:meth:`MorphRig.skin_pose`) follow
the shape weight :func:`shape_weight`, the decay of a unit offset at rest,
``1 - x(u) / x0`` with ``v0 = 0``: ``10 s^3 - 15 s^4 + 6 s^5``, ``s = u / L``
-- also the bone length of a bone that does not move in either clip.

Everything is vectorised over joints and samples (shapes ``(N, M, ...)``);
no loop over either.
"""
from __future__ import annotations

import numpy as np

from .quat import qbetween, qconj, qfrom_axis_angle, qmul, qto_axis_angle, rotate_about_axis

__all__ = ["BLENDS", "quintic_params", "quintic", "shape_weight", "Inertialization"]

BLENDS = ("crossfade", "inertialize")


# ----------------------------------------------------------------- the quintic
def quintic_params(x0, v0, T):
    """Bollo's clamped quintic for offsets ``x0 >= 0`` and rates ``v0`` (same
    shape): ``(coef (..., 6), T (...))``, ``x(u) = sum coef[k] u^k`` for
    ``u < T``, 0 after; ``T`` the window, shortened where ``v0 < 0`` so that
    ``x`` does not overshoot zero."""
    x0 = np.asarray(x0, np.float64)
    v0 = np.minimum(np.asarray(v0, np.float64), 0.0)  # moving away from zero: no velocity
    T = np.broadcast_to(np.asarray(T, np.float64), x0.shape)
    Tc = np.where(v0 < 0.0, np.minimum(T, -5.0 * x0 / np.where(v0 < 0.0, v0, -1.0)), T)
    Tc = np.maximum(Tc, 1e-12)
    a0 = np.maximum(0.0, (-8.0 * v0 * Tc - 20.0 * x0) / Tc ** 2)
    T2 = Tc * Tc
    c5 = -(a0 * T2 + 6.0 * v0 * Tc + 12.0 * x0) / (2.0 * T2 * T2 * Tc)
    c4 = (3.0 * a0 * T2 + 16.0 * v0 * Tc + 30.0 * x0) / (2.0 * T2 * T2)
    c3 = -(3.0 * a0 * T2 + 12.0 * v0 * Tc + 20.0 * x0) / (2.0 * T2 * Tc)
    coef = np.stack([x0, v0, 0.5 * a0, c3, c4, c5], axis=-1)
    return coef, Tc


def quintic(coef, Tc, u):
    """``x(u)`` for params from :func:`quintic_params` (shape ``P``) at times
    ``u (N,)``: ``(N,) + P``; ``x0`` before 0, exactly 0 from ``T`` on."""
    u = np.asarray(u, np.float64).reshape((-1,) + (1,) * Tc.ndim)
    uc = np.clip(u, 0.0, Tc)
    x = coef[..., 5]
    for k in (4, 3, 2, 1, 0):  # Horner
        x = x * uc + coef[..., k]
    return np.where(u >= Tc, 0.0, x)


def shape_weight(u, length):
    """The figure's morph weight ``u`` seconds into a window of ``length``:
    ``1 - x(u) / x0`` for an offset at rest, ``10 s^3 - 15 s^4 + 6 s^5``."""
    s = np.clip(np.asarray(u, np.float64) / float(length), 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


# ----------------------------------------------------------------- offsets
def _rotation_offset(q_now, q_prev, h):
    """Angles ``x0 (M,)``, unit axes ``(M, 3)`` and rates ``v0 (M,)`` of rotation
    offsets ``q_now``, ``q_prev (M, 4)`` one step ``h`` apart (zero axis and
    angle where there is no offset)."""
    q_now = q_now * np.where(q_now[..., :1] < 0.0, -1.0, 1.0)
    q_prev = q_prev * np.where(np.sum(q_prev * q_now, axis=-1, keepdims=True) < 0.0, -1.0, 1.0)
    axis, x0 = qto_axis_angle(q_now)
    some = axis.any(axis=-1)  # a unit axis where there is an offset, 0 where not
    xm = 2.0 * np.arctan2(np.sum(q_prev[..., 1:] * axis, axis=-1), q_prev[..., 0])  # twist about the axis
    return x0, axis, np.where(some, (x0 - xm) / h, 0.0)


def _vector_offset(d_now, d_prev, h):
    """Lengths ``x0``, unit directions and rates ``v0`` of vector offsets ``(..., 3)``."""
    x0 = np.linalg.norm(d_now, axis=-1)
    some = x0 > 0.0
    n = np.where(some[..., None], d_now / np.maximum(x0, 1e-300)[..., None], 0.0)
    return x0, n, np.where(some, (x0 - np.sum(d_prev * n, axis=-1)) / h, 0.0)


class Inertialization:
    """Inertialization of ``rig``'s two clips over ``plan``'s window (module docstring).

    rig: a :class:`~.morph.MorphRig`, already re-aligned for ``plan``
    (:meth:`MorphRig.realign`); plan: a :class:`~.morph.plan.TransitionPlan`
    (its curve is not used: the decay is the quintic's; with time warping B's
    clock is the plan's).  Built once per plan; :meth:`pose` per batch.
    """

    def __init__(self, rig, plan):
        self.rig, self.plan = rig, plan
        fa = rig.motions[0].fps
        h = 1.0 / fa
        # B's clock rate as the window opens (1, or PB / PA under time warp)
        rb = plan.periods[1] / plan.periods[0] if plan.periods is not None else 1.0
        ta = np.array([plan.a_start - h, plan.a_start])
        tb = np.array([plan.b_start - h * rb, plan.b_start])
        (La, Lb), (pa, pb), (oa, ob) = rig.side_poses(ta, tb)
        size = max(rig.meta.a.size(), rig.meta.b.size(), 1e-9)
        self._eps = 1e-9 * size
        L = plan.length
        # rotations
        qo = qmul(La, qconj(Lb))  # (2, M, 4): prev, now
        x0, self.rot_axis, v0 = _rotation_offset(qo[1], qo[0], h)
        self.rot = quintic_params(x0, v0, L)
        # bone lengths (signed offset, decayed in magnitude)
        la, lb = np.linalg.norm(oa, axis=-1), np.linalg.norm(ob, axis=-1)
        dl = la - lb
        self.len_sign = np.where(dl[1] < 0.0, -1.0, 1.0)
        self.len = quintic_params(np.abs(dl[1]), self.len_sign * (dl[1] - dl[0]) / h, L)
        # bone directions: B's, rotated onto A's; a one-side bone keeps A's (B's) own
        self.dir_a = oa[1] / np.maximum(la[1], 1e-300)[:, None]
        both = (la > self._eps) & (lb > self._eps)
        qd = np.where(both[..., None], qbetween(ob, oa), np.array([1.0, 0.0, 0.0, 0.0]))
        xd, self.dir_axis, vd = _rotation_offset(qd[1], qd[0], h)
        self.dir = quintic_params(xd, vd, L)
        # root
        xr, self.root_dir, vr = _vector_offset(pa[1] - pb[1], pa[0] - pb[0], h)
        self.root = quintic_params(xr, vr, L)

    def weight(self, t):
        """The figure's morph weight at timeline times ``t`` (:func:`shape_weight`)."""
        return shape_weight(np.asarray(t, np.float64) - self.plan.start, self.plan.length)

    def offsets(self, u):
        """The remaining offset magnitudes ``u (N,)`` seconds after the switch:
        dict of ``rot``, ``dir`` (radians), ``len`` (signed, A's minus B's) ``(N, M)``
        and ``root`` ``(N,)``."""
        return {"rot": quintic(*self.rot, u), "dir": quintic(*self.dir, u),
                "len": self.len_sign * quintic(*self.len, u), "root": quintic(*self.root, u)}

    def pose(self, t):
        """Meta poses at timeline times ``t (N,)``: ``(local_rot (N, M, 4),
        root_pos (N, 3), local_pos (N, M, 3), w (N,))`` as
        :meth:`MorphRig.pose` gives them, plus the shape weight."""
        rig, plan = self.rig, self.plan
        t = np.atleast_1d(np.asarray(t, np.float64))
        ta, tb, w = plan.times(t)
        u = t - plan.start
        inside = (u > 0.0) & (u < plan.length)
        N, M = t.shape[0], rig.M
        lr, root, lp = np.empty((N, M, 4)), np.empty((N, 3)), np.empty((N, M, 3))
        o = np.nonzero(~inside)[0]
        if o.size:  # A before, B after: the crossfade's own evaluation at w = 0 / 1
            lr[o], root[o], lp[o] = rig.pose(ta[o], tb[o], np.where(u[o] <= 0.0, 0.0, 1.0))
        i = np.nonzero(inside)[0]
        if i.size:
            lr[i], root[i], lp[i] = self._inside(u[i], tb[i])
        return lr, root, lp, self.weight(t)

    def _inside(self, u, tb):
        """B at clip times ``tb`` with the offsets ``u`` seconds after the switch."""
        Ls, roots, offs = self.rig.side_poses(tb, tb, sides=(1,))
        x = self.offsets(u)
        lr = qmul(qfrom_axis_angle(self.rot_axis, x["rot"]), Ls[1])
        ob = offs[1]
        lb = np.sqrt(np.einsum("nmk,nmk->nm", ob, ob))
        base = np.where((lb > self._eps)[..., None], ob / np.maximum(lb, 1e-300)[..., None], self.dir_a)
        d = rotate_about_axis(self.dir_axis, x["dir"], base)
        ln = np.maximum(lb + x["len"], 0.0)
        r = roots[1] + x["root"][:, None] * self.root_dir
        lp = d * ln[..., None]
        lp[:, 0] = r
        return lr, r, lp
