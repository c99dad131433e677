"""The joint limits of a morph :class:`~.session.Session`'s window
(:mod:`morphplayer.core.morph_limits`), as a mixin the Session inherits: the
limits derived once per rig, whether the window goes past one at all (else
the fast path draws it, bit for bit as without limits), and one pose limited."""
from __future__ import annotations

import numpy as np


class SessionLimits:
    """Joint-limit state and checks of :class:`~.session.Session` (needs its
    ``rig``, ``plan``, ``inertial``, ``meta`` and ``limits_on``)."""

    @property
    def joint_limits(self):
        """The meta joints' limits (:func:`~morphplayer.core.morph_limits.meta_limits`,
        derived from both clips on first use), or None: limits off or none known."""
        if not self.limits_on:
            return None
        if self._limits_key is not self.rig:
            from ..core.morph_limits import meta_limits
            self._limits, self._limits_key = meta_limits(self.rig), self.rig
        return self._limits

    def set_limits(self, on: bool) -> None:
        """Joint limits on or off (on by default where the clips give them)."""
        self.limits_on = bool(on)
        self._contact_track = None   # its plants were baked over the limited (or pure) window

    #: below this (radians) past a range, the soft limit moves a rotation by
    #: less than ``x^3 / (3 margin^2)`` ~ 1e-8: a window that never goes further
    #: is drawn by the fast path
    LIMIT_CHECK = 1e-3

    def _window_needs_limits(self) -> bool:
        """Whether the window goes past a joint limit anywhere, found once per
        rig, plan and blend from the window sampled at 240 Hz (vectorised); a
        window that does not is drawn by the fast path, bit for bit as without
        limits."""
        lim = self.joint_limits
        if lim is None:
            return False
        key = (self.rig, self.plan, self.inertial)
        if getattr(self, "_need_key", None) != key:
            p = self.plan
            ts = np.linspace(p.start, p.end, max(32, int(p.length * 240)))[1:-1]
            if self.inertial is not None:
                lr = self.inertial.pose(ts)[0]
            else:
                ta, tb, w = p.times(ts)
                lr = self.rig.pose(ta, tb, w)[0]
            idx = lim.indices(self.meta.skeleton)
            ok = idx >= 0
            ex = lim.select(ok).excess(lr[:, idx[ok]]) if ok.any() else np.zeros(1)
            self._need, self._need_key = bool(ex.max(initial=0.0) > self.LIMIT_CHECK), key
        return self._need

    def _limit(self, lr):
        """``(lr', mask (M,) or None)``: one meta pose ``lr (1, M, 4)`` of the
        window under the joint limits (as it is where none apply)."""
        lim = self.joint_limits
        if lim is None:
            return lr, None
        from ..core.morph_limits import limit_poses
        out, rep = limit_poses(lim, self.meta.skeleton, lr)
        return (out, rep.mask[0]) if rep.hits else (lr, None)
