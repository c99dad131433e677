"""The player's foot contacts: the planted morph as corrections to its live evaluation.

The player evaluates the morph live, frame by frame; planting needs the whole
window at once (anchors are means over contact runs).  A :class:`ContactTrack`
bakes the session's window on A's frame grid (the frames :func:`.export.bake`
and ``transition`` write there, crossfaded or inertialized as the session's
blend is; looping clips wrap in the rig), plants it
(:func:`morphplayer.core.morph_contacts.plant_morph`, as ``transition`` does:
nothing outside the window changes) and keeps only what planting changed, per
baked frame:
a delta rotation of each joint it turned (hips, knees, ankles) and the
change of each translation (the pelvis drop).  :meth:`apply` lays the
deltas, interpolated between baked frames, over any pose the rig evaluates
at time ``t``; outside ``(t0, t1)`` (bounded by frames the planting left
exactly as they were) there is nothing to apply, so the live evaluation is
untouched there.  Under inertialization the window is baked by
:class:`~morphplayer.core.inertialize.Inertialization` and held to the
session's joint limits first, as ``transition --blend inertialize`` writes it
(bake, limits, then planting), so the corrections lay over the limited pose
the player draws.
"""
from __future__ import annotations

import numpy as np

from ..core.contacts import runs
from ..core.quat import qconj, qmul, qslerp

__all__ = ["ContactTrack"]


class ContactTrack:
    """Corrections of one session state (module doc).  ``spans``: ``[(t0, t1,
    row)]`` the contact runs of the planted meta effectors (seconds; ``row``
    numbers the effectors), for the timeline."""

    def __init__(self, session):
        import math

        from ..core.morph_contacts import plant_morph
        from ..core.motion import Motion
        plan, rig = session.plan, session.rig
        fps = session.a.motion.fps
        self.fps = fps
        self.t0 = self.t1 = None
        self.spans = []
        # The window's frames on A's frame grid (as export.bake and transition
        # have them); looping clips wrap inside the rig.
        k0 = int(math.ceil(plan.start * fps - 1e-9))
        k1 = int(math.floor(plan.end * fps + 1e-9))
        if k1 - k0 < 2:
            return
        t = np.arange(k0, k1 + 1) / fps
        ta, tb, w = plan.times(t)
        inert = session.inertial
        sa, sb = rig.sample_times(ta, tb)
        if inert is None:
            lr, root, lp = rig.pose(ta, tb, w)
            sa = np.where(w < 1.0, sa, np.nan)
        else:  # B from the switch on, A's offset decaying; w is the shape weight (as export.bake)
            lr, root, lp = inert.pose(t)[:3]
            w = inert.weight(t)
            sa = np.where(t <= plan.start + 1e-12, sa, np.nan)   # A is not sampled after the switch
        lim = session.joint_limits
        if lim is not None:  # planted over the limited window, as export.bake then transition
            from ..core.morph_limits import limit_poses
            held, rep = limit_poses(lim, session.meta.skeleton, lr)
            lr = held if rep.hits else lr
        m = Motion(session.meta.skeleton, fps, lr, root, lp)
        sb = np.where(w > 0.0, sb, np.nan)
        res = plant_morph(m, session.meta, session.a.motion, session.b.motion, sa, sb, w,
                          window=(0, len(t) - 1))
        p = res.motion
        a, b, col = runs(res.target_contacts)
        self.spans = [(float(t[s]), float(t[e - 1]), int(c)) for s, e, c in zip(a, b, col)]
        lp0, lp1 = m.translations(), p.translations()
        turned = np.any(p.local_rot != m.local_rot, axis=(0, 2))
        moved = np.any(lp1 != lp0, axis=(0, 2))
        changed = np.any(p.local_rot != m.local_rot, axis=(1, 2)) | np.any(lp1 != lp0, axis=(1, 2))
        if not changed.any():
            return
        self.k0 = k0
        # Only between the frames next to those planting changed: elsewhere the
        # live evaluation is used as it is (bit for bit the crossfade's).
        f = np.nonzero(changed)[0]
        self.t0, self.t1 = float(t[max(f[0] - 1, 0)]), float(t[min(f[-1] + 1, len(t) - 1)])
        self.joints = np.nonzero(turned)[0]
        self.delta = qmul(p.local_rot[:, self.joints], qconj(m.local_rot[:, self.joints]))   # (F, k, 4)
        self.tjoints = np.nonzero(moved)[0]
        self.shift = (lp1 - lp0)[:, self.tjoints]                                          # (F, k, 3)
        self.frames = len(t)

    def applies(self, t: float) -> bool:
        return self.t0 is not None and self.t0 < t < self.t1  # at t0, t1 the corrections are 0

    def apply_rows(self, times, lr: np.ndarray, lp: np.ndarray) -> None:
        """:meth:`apply` on the rows of ``lr (N, M, 4)``, ``lp (N, M, 3)``
        whose times ``times (N,)`` it :meth:`applies` to; the others are left
        exactly as they are."""
        times = np.asarray(times, np.float64)
        rows = np.nonzero((times > self.t0) & (times < self.t1))[0] if self.t0 is not None else []
        if len(rows):
            r, p = lr[rows], lp[rows]
            self.apply(times[rows], r, p)
            lr[rows], lp[rows] = r, p

    def apply(self, t, lr: np.ndarray, lp: np.ndarray) -> None:
        """Lay the corrections at time(s) ``t`` (scalar or ``(N,)``) over meta
        poses, in place: ``lr (..., M, 4)`` local rotations, ``lp (..., M, 3)``
        translations (``lp[..., 0, :]`` the root), one pose per time."""
        f = np.clip(np.asarray(t, np.float64) * self.fps - self.k0, 0.0, self.frames - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), max(self.frames - 2, 0))
        i1 = np.minimum(i0 + 1, self.frames - 1)
        u = f - i0
        if len(self.joints):
            d = qslerp(self.delta[i0], self.delta[i1], np.asarray(u)[..., None])
            lr[..., self.joints, :] = qmul(d, lr[..., self.joints, :])
        if len(self.tjoints):
            uu = np.asarray(u)[..., None, None]
            lp[..., self.tjoints, :] += (1.0 - uu) * self.shift[i0] + uu * self.shift[i1]

    def batch(self, rig, times, ta, tb, w, inside, out=None, limit=None):
        """:meth:`Session.evaluate_batch` with contacts: the times ``inside``
        the planted span by the readable path with the corrections (as
        :meth:`Session.evaluate` draws one), the others by the crossfade's own
        evaluation; a :class:`~morphplayer.core.morph.RigOutput`, written into
        ``out`` (an earlier batch's) where given, as the crowd path does;
        ``limit(lr) -> lr``: the joint limits, applied before the corrections
        (transfer -> limits -> contacts, as :meth:`Session.evaluate`)."""
        from ..core.morph import RigOutput
        i, o = np.nonzero(inside)[0], np.nonzero(~inside)[0]
        lr, _, lp = rig.pose(ta[i], tb[i], w[i])
        if limit is not None:
            lr = limit(lr)
        self.apply(times[i], lr, lp)
        parts = [(i, rig.skin_pose(lr, lp, w[i]))]
        if o.size:
            parts.append((o, rig.evaluate(ta[o], tb[o], w[o])))
        N = times.shape[0]

        def merge(get, dst=None):
            first = np.asarray(get(parts[0][1]))
            res = np.empty((N,) + first.shape[1:], np.float64) if dst is None else dst
            for idx, r in parts:
                res[idx] = get(r)
            return res
        if out is None:
            return RigOutput(merge(lambda r: r.world), merge(lambda r: r.length),
                             [merge(lambda r, k=k: r.skin[k]) for k in (0, 1)],
                             [merge(lambda r, k=k: r.sigma[k]) for k in (0, 1)])
        merge(lambda r: r.world, out.world)
        merge(lambda r: r.length, out.length)
        for k in (0, 1):
            merge(lambda r, k=k: r.skin[k], out.skin[k])
            merge(lambda r, k=k: r.sigma[k], out.sigma[k])
        return out
