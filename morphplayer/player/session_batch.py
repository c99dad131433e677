"""A morph :class:`~.session.Session` evaluated for many characters at once
(a crowd, each at its own timeline time), as a mixin the Session inherits:
the crossfade by the rig's batch path, inertialization by its pose path
inside the window, the rows a joint limit holds redrawn limited, foot
contacts by the planted path (:mod:`.contacts_track`)."""
from __future__ import annotations

import numpy as np

from .frames import CharacterFrame, FrameBatch


class SessionBatch:
    """:meth:`evaluate_batch` of :class:`~.session.Session` (needs its ``plan``,
    ``rig``, ``inertial``, ``contacts``, ``contact_track``, ``joint_limits``,
    ``meta`` and ``_window_needs_limits``)."""

    def evaluate_batch(self, times, out: "FrameBatch | None" = None) -> FrameBatch:
        """N characters at timeline times ``times (N,)`` at once (a crowd).

        ``out``: an earlier batch of the same size whose (crowd-path) arrays are
        overwritten rather than new ones allocated -- what a renderer that
        uploads them every frame wants; the earlier batch then shows this frame."""
        times = np.asarray(times, np.float64).reshape(-1)
        ta, tb, w = self.plan.times(times)
        inert = self.inertial
        if inert is not None:
            out, w = self._inertial_batch(times, ta, tb, w)
            a_used = times <= self.plan.start
        else:
            track = self.contact_track() if self.contacts else None
            inside = np.zeros(times.shape, bool) if track is None else (times > track.t0) & (times < track.t1)
            limits = times.shape[0] <= self.rig.SMALL and self._window_needs_limits()  # a crowd: unlimited
            if inside.any():  # foot contacts: those times by the planted path (.contacts_track)
                limit = None
                if limits:
                    from ..core.morph_limits import limit_poses
                    limit = lambda lr: limit_poses(self.joint_limits, self.meta.skeleton, lr)[0]  # noqa: E731
                out = track.batch(self.rig, times, ta, tb, w, inside, None if out is None else out._out, limit)
            else:
                out = self.rig.evaluate(ta, tb, w, out=None if out is None else out._out)
            a_used = w < 1.0
            if limits:  # the rows the planted path did not draw
                out = self._limit_batch(out, ta, tb, w, skip=inside)
        sa, sb = self.rig.sample_times(ta, tb)
        a_t = np.where(a_used, sa, np.nan)
        b_t = np.where(w > 0.0, sb, np.nan)
        chars = (CharacterFrame(out.skin[0], out.sigma[0], 1.0 - w), CharacterFrame(out.skin[1], out.sigma[1], w))
        return FrameBatch(times, w, a_t, b_t, chars, out)

    def _inertial_batch(self, times, ta, tb, w):
        """:meth:`evaluate_batch` under inertialization: the times inside the
        window by :class:`Inertialization` and :meth:`MorphRig.skin_pose`, the
        others by the crossfade's own evaluation at ``w`` = 0 / 1 (its crowd
        path for many).  Returns ``(RigOutput, w)``."""
        from ..core.morph import RigOutput
        inert, rig = self.inertial, self.rig
        u = times - self.plan.start
        inside = (u > 0.0) & (u < self.plan.length)
        w = inert.weight(times)
        parts = []
        i, o = np.nonzero(inside)[0], np.nonzero(~inside)[0]
        if i.size:
            lr, _, lp, _ = inert.pose(times[i])
            if self._window_needs_limits():
                from ..core.morph_limits import limit_poses
                lr = limit_poses(self.joint_limits, self.meta.skeleton, lr)[0]
            track = self.contact_track() if self.contacts else None
            if track is not None:  # foot contacts, as evaluate (.contacts_track)
                track.apply_rows(times[i], lr, lp)
            parts.append((i, rig.skin_pose(lr, lp, w[i])))
        if o.size:
            parts.append((o, rig.evaluate(ta[o], tb[o], np.where(u[o] <= 0.0, 0.0, 1.0))))
        if len(parts) == 1:
            return parts[0][1], w
        N = times.shape[0]

        def merge(get):
            first = np.asarray(get(parts[0][1]))
            res = np.empty((N,) + first.shape[1:], np.float64)
            for idx, r in parts:
                res[idx] = get(r)
            return res
        return RigOutput(merge(lambda r: r.world), merge(lambda r: r.length),
                         [merge(lambda r: r.skin[k]) for k in (0, 1)],
                         [merge(lambda r: r.sigma[k]) for k in (0, 1)]), w

    def _limit_batch(self, out, ta, tb, w, skip=None):
        """``out`` (a few characters' crossfade) with the rows where a joint limit
        holds a meta joint redrawn from the limited pose, as :meth:`evaluate` does
        (``skip (N,)``: rows already drawn limited, by the contacts' path)."""
        from ..core.morph import RigOutput
        from ..core.morph_limits import limit_poses
        keep = (w > 0.0) & (w < 1.0)
        if skip is not None:
            keep &= ~skip
        rows = np.nonzero(keep)[0]
        if rows.size == 0:
            return out
        rig = self.rig
        lr, _, lp = rig.pose(ta[rows], tb[rows], w[rows])
        lr, rep = limit_poses(self.joint_limits, self.meta.skeleton, lr)
        hit = rep.mask.any(axis=1)
        if not hit.any():
            return out
        sub = rig.skin_pose(lr[hit], lp[hit], w[rows][hit])
        r = rows[hit]

        def put(full, part):
            full = np.array(full, copy=True)
            full[r] = part
            return full
        return RigOutput(put(out.world, sub.world), put(out.length, sub.length),
                         [put(a, b) for a, b in zip(out.skin, sub.skin)],
                         [put(a, b) for a, b in zip(out.sigma, sub.sigma)])
