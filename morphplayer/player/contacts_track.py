"""The player's foot contacts: the planted morph as corrections to its live evaluation.

The player evaluates the morph live, frame by frame; planting needs the whole
window at once (anchors are means over contact runs).  A :class:`ContactTrack`
bakes the session's morph (:func:`.export.bake`, the same clip ``transition``
writes), plants it over the window (:func:`morphplayer.core.morph_contacts.plant_morph`,
as ``transition`` does) and keeps only what planting changed, per baked frame:
a delta rotation of each joint it turned (hips, knees, ankles) and the
change of each translation (the pelvis drop).  :meth:`apply` lays the
deltas, interpolated between baked frames, over any pose the rig evaluates
at time ``t``; outside ``[t0, t1]`` (frames the planting left exactly as they
were) there is nothing to apply, so the live evaluation is untouched there.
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
        from ..core.morph_contacts import plant_morph
        from .export import bake
        baked = bake(session)
        rep, m = baked.report, baked.motion
        self.fps = m.fps
        self.t0 = self.t1 = None
        self.spans = []
        win = rep["window"]
        if win["start"] is None:
            return
        nan = lambda xs: np.array([np.nan if x is None else x for x in xs], np.float64)  # noqa: E731
        res = plant_morph(m, session.meta, session.a.motion, session.b.motion, nan(rep["a_time"]),
                          nan(rep["b_time"]), np.array(rep["weights"], np.float64), window=(win["start"], win["end"]))
        p = res.motion
        a, b, col = runs(res.target_contacts)
        self.spans = [(float(s) / m.fps, float(e - 1) / m.fps, int(c)) for s, e, c in zip(a, b, col)]
        lp0, lp1 = m.translations(), p.translations()
        turned = np.any(p.local_rot != m.local_rot, axis=(0, 2))
        moved = np.any(lp1 != lp0, axis=(0, 2))
        changed = np.any(p.local_rot != m.local_rot, axis=(1, 2)) | np.any(lp1 != lp0, axis=(1, 2))
        if not changed.any():
            return
        f = np.nonzero(changed)[0]
        self.t0, self.t1 = float(max(f[0] - 1, 0)) / m.fps, float(min(f[-1] + 1, m.num_frames - 1)) / m.fps
        self.joints = np.nonzero(turned)[0]
        self.delta = qmul(p.local_rot[:, self.joints], qconj(m.local_rot[:, self.joints]))   # (F, k, 4)
        self.tjoints = np.nonzero(moved)[0]
        self.shift = (lp1 - lp0)[:, self.tjoints]                                          # (F, k, 3)
        self.frames = m.num_frames

    def applies(self, t: float) -> bool:
        return self.t0 is not None and self.t0 <= t <= self.t1

    def apply(self, t: float, lr: np.ndarray, lp: np.ndarray) -> None:
        """Lay the corrections at time ``t`` over one meta pose, in place:
        ``lr (M, 4)`` local rotations, ``lp (M, 3)`` translations (``lp[0]`` the root)."""
        f = min(max(t * self.fps, 0.0), self.frames - 1.0)
        i0 = min(int(np.floor(f)), max(self.frames - 2, 0))
        i1 = min(i0 + 1, self.frames - 1)
        u = f - i0
        if len(self.joints):
            d = qslerp(self.delta[i0], self.delta[i1], u)
            lr[self.joints] = qmul(d, lr[self.joints])
        if len(self.tjoints):
            lp[self.tjoints] += (1.0 - u) * self.shift[i0] + u * self.shift[i1]
