"""Baking a morph :class:`~morphplayer.player.session.Session` into one clip.

An export has an end: both clips play clamped (never looping), OUT's frame
grid runs at A's frame rate from timeline time 0 to the session's end
(A up to the window, the window, then B to its end).  :func:`bake` samples
the session's own plan and rig (or its inertialization) over that grid and
returns :class:`Baked` -- the meta-skeleton :class:`~morphplayer.core.motion.Motion`
and the report (``morphplayer transition`` writes both, DESIGN.md)::

    {"joints": [{"name", "a", "b"}], "window": {"start", "end"},
     "frame_time": dt, "a_time": [...], "b_time": [...], "weights": [...],
     "blend": "inertialize"}

``window`` holds the first and last OUT frame inside the window;
``a_time[k]``/``b_time[k]`` are the clip times (s) sampled for frame k,
null where that clip is not shown; ``weights[k]`` the morph weight (under
inertialization the figure's shape weight, and ``"blend"`` ends the report;
a crossfade's report has no ``blend``).

The checks an export needs beyond the Session's own -- a window that fits
both *clamped* clips, whole ``--at`` frames -- raise
:class:`~morphplayer.core.motion_match.WindowError` (``side`` 0 = A, 1 = B)
so that a caller can name the file: :func:`check_length` and
:func:`check_frames` before the Session is built, :func:`bake` for a
window that runs past a clip's end.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ..core.motion import Motion
from ..core.motion_match import WindowError

__all__ = ["DEFAULT_LENGTH", "Baked", "window_length", "check_length", "check_frames", "bake", "format_report"]

DEFAULT_LENGTH = 1.5  # seconds: the window a walk-to-walk morph reads well at
_CHUNK = 4096         # frames posed at once: bounded memory for long clips


@dataclass(frozen=True)
class Baked:
    """A baked morph: ``motion`` on the meta-skeleton in the session's frame
    (Y up, metres; :func:`~morphplayer.core.units.into_file_frame` puts it back
    into a file's), ``report`` the dict of the module docstring."""
    motion: Motion
    report: dict
    held: tuple = ()  # meta joints the joint limits held in the window (names)

    @property
    def num_frames(self) -> int:
        return self.motion.num_frames


def window_length(ma: Motion, mb: Motion, length: float | None = None) -> float:
    """The window length (s): ``length`` when given, else :data:`DEFAULT_LENGTH`
    or three quarters of the shorter clip when that is shorter (a game clip is
    often shorter than the default window: fit it rather than refuse)."""
    if length is not None:
        return float(length)
    return min(DEFAULT_LENGTH, 0.75 * min(ma.duration, mb.duration))


def check_length(ma: Motion, mb: Motion, length: float) -> None:
    """Raise :class:`WindowError` when a window of ``length`` s is longer than
    clip A or B (clamped clips: the window must fit inside each)."""
    for s, m in enumerate((ma, mb)):
        if length > m.duration + 1e-9:
            raise WindowError(s, f"the window ({length:g} s) is longer than {'AB'[s]} ({m.duration:g} s, "
                                 f"{m.num_frames} frames)")


def check_frames(ma: Motion, mb: Motion, at) -> None:
    """Raise :class:`WindowError` unless ``at`` is ``"auto"`` or ``(FA, FB)``
    whole frames of A and B."""
    if at == "auto":
        return
    for s, (f, m) in enumerate(zip(at, (ma, mb))):
        if not (0 <= f <= m.num_frames - 1) or f != int(f):
            raise WindowError(s, f"frame {f:g} is not a frame of {'AB'[s]} (0..{m.num_frames - 1})")


def _r(x, nd=9):
    return None if x is None else round(float(x), nd)


def bake(session, name: str | None = None) -> Baked:
    """Sample ``session`` (both clips clamped) over A's frame grid; the
    window's frames held to the session's joint limits where it has them on
    (``Baked.held`` names the meta joints held), as the player draws them.

    ``name``: the Motion's name.  Raises :class:`WindowError` when the
    window runs past the end of A or B."""
    plan, rig, meta = session.plan, session.rig, session.meta
    ma, mb = session.a.motion, session.b.motion
    for s, (t0, t1, m) in enumerate(((plan.a_start, plan.a_end, ma), (plan.b_start, plan.b_end, mb))):
        if t1 > m.duration + 1e-6:
            raise WindowError(s, f"the window from {'AB'[s]}'s frame {t0 * m.fps:g} ({t0:.3f} s) runs past "
                                 f"its end ({m.duration:.3f} s)")
    fps = ma.fps
    total = plan.end + max(0.0, mb.duration - plan.b_end)
    n = int(math.floor(total * fps + 1e-6)) + 1
    t = np.arange(n) / fps
    ta, tb, w = plan.times(t)
    inert = session.inertial
    lr, root, lp = [], [], []
    for s in range(0, n, _CHUNK):
        if inert is None:
            r = rig.pose(ta[s:s + _CHUNK], tb[s:s + _CHUNK], w[s:s + _CHUNK])
        else:
            r = inert.pose(t[s:s + _CHUNK])
        lr.append(r[0]); root.append(r[1]); lp.append(r[2])
    a_used = w < 1.0
    if inert is not None:  # A is not sampled after the switch; w is the shape weight
        w = inert.weight(t)
        a_used = t <= plan.start + 1e-12
    motion = Motion(meta.skeleton, fps, np.concatenate(lr), np.concatenate(root), np.concatenate(lp), name)
    sa, sb = rig.sample_times(ta, tb)
    eps = 1e-9
    inside = np.nonzero((t >= plan.start - eps) & (t <= plan.end + eps))[0]
    report = {
        "joints": meta.joint_names(),
        "window": {"start": int(inside[0]) if inside.size else None, "end": int(inside[-1]) if inside.size else None},
        "frame_time": _r(1.0 / fps, 12),
        "a_time": [_r(x) if used else None for x, used in zip(sa.tolist(), a_used.tolist())],
        "b_time": [_r(x) if wk > 0.0 else None for x, wk in zip(sb.tolist(), w.tolist())],
        "weights": [_r(x) for x in w.tolist()],
    }
    if session.settings.blend != "crossfade":  # a crossfade's report stays as it was
        report["blend"] = session.settings.blend
    return _limit_window(session, Baked(motion, report))


def _limit_window(session, baked: Baked) -> Baked:
    """``baked`` with the session's joint limits (None: off or none known)
    applied to its window frames, as the player draws them; the frames
    outside the window are the clips' own and stay as they are."""
    lim = getattr(session, "joint_limits", None)
    win = baked.report["window"]
    if lim is None or win["start"] is None:
        return baked
    from ..core.morph_limits import limit_poses
    m = baked.motion
    where = np.zeros(m.num_frames, bool)
    where[win["start"]:win["end"] + 1] = True
    lr, rep = limit_poses(lim, m.skeleton, m.local_rot, where)
    if not rep.hits:
        return baked
    motion = Motion(m.skeleton, m.fps, lr, m.root_pos, m.local_pos, m.name)
    return Baked(motion, baked.report, tuple(h.name for h in rep.hits))


def format_report(report: dict) -> str:
    """The report file's text (JSON, one-space indent, a final newline)."""
    return json.dumps(report, indent=1) + "\n"
