"""What the transition panel and the timeline ask of a session: the morph
window's settings and their choices, the frame matching's distances and
candidates, the weight curve, and the settings as the scene file writes them.

Each takes the session (the player protocol); without a morph
(``is_morph`` False) the window queries answer None.  The panels import
this module themselves.
"""
from __future__ import annotations

import numpy as np


def has_transition(session) -> bool:
    """Whether the session morphs (two characters and a valid map): the
    protocol's ``is_morph``."""
    return bool(getattr(session, "is_morph", False))


def curve_names() -> list:
    from ..core.morph.plan import CURVES
    return list(CURVES)


def blend_names() -> list:
    from ..core.inertialize import BLENDS
    return list(BLENDS)


def transition_settings(session) -> dict:
    """``{"at": (a frame, b frame), "auto": bool, "length": s, "curve": name,
    "time_warp": bool, "blend": name}``; ``at`` is where the window opens now (the best
    match's frames when automatic)."""
    st, plan = session.settings, session.plan
    fa, fb = session.a.motion.fps, session.b.motion.fps
    at = (int(round(plan.a_start * fa)), int(round(plan.b_start * fb)))
    return {"at": at, "auto": st.at == "auto", "length": st.length, "curve": st.curve,
            "time_warp": st.time_warp, "blend": st.blend}


def set_transition(session, **changes) -> None:
    """``at=(i, j) | "auto"``, ``length=``, ``curve=``, ``time_warp=``, ``blend=``; bad
    values raise (ValueError) and change nothing."""
    at = changes.get("at")
    if at is not None and at != "auto":
        changes["at"] = (float(at[0]), float(at[1]))
    session.set_transition(**changes)


def max_transition_length(session) -> float:
    """The longest window the clips allow (a clamped clip bounds it)."""
    lims = [c.motion.duration for c in session.characters if not c.loop]
    if lims:
        return float(min(lims))
    return float(max(c.motion.duration for c in session.characters))


DISTANCE_KINDS = ("over the window", "per frame")


def distance_key(session, kind: str = DISTANCE_KINDS[0]):
    """Changes whenever the matrix would: the meta-skeleton (map, twists) and the window length."""
    return (id(session.meta), session.settings.length, kind)


def distance_matrix(session, kind: str = DISTANCE_KINDS[0]):
    """``(D, (a frames per cell, b frames per cell))``: the pose distance of the
    session's frame matching (:mod:`morphplayer.core.motion_match`), summed
    over the window from each pair of start frames ("over the window", what
    the candidates minimise; ``inf`` where a window does not fit) or between
    single frames ("per frame"), at its analysis rate."""
    m = session.matches
    D = m.costs if kind == DISTANCE_KINDS[0] else m.distances
    return np.asarray(D), (session.a.motion.fps / m.rate, session.b.motion.fps / m.rate)


def candidates(session) -> list:
    """Ranked ``[(a frame, b frame, cost)]``, best first."""
    fa, fb = session.a.motion.fps, session.b.motion.fps
    return [(m.a_time * fa, m.b_time * fb, m.cost) for m in session.matches.matches]


def weights(session, u):
    """``w(u)`` of the session's curve for ``u`` in 0..1 (inertialization: the
    figure's shape weight)."""
    from ..core.inertialize import shape_weight
    from ..core.morph.plan import weight
    if getattr(session.settings, "blend", "crossfade") == "inertialize":
        return np.asarray(shape_weight(np.asarray(u, np.float64), 1.0))
    return np.asarray(weight(np.asarray(u, np.float64), session.settings.curve))


def window_position(session, t):
    """``u`` in 0..1 of time ``t`` inside the window, or None outside it."""
    win = transition_window(session)
    if win is None or not win[0] <= t <= win[1] or win[1] <= win[0]:
        return None
    return (t - win[0]) / (win[1] - win[0])


def weight_at(session, t):
    """The morph weight at time ``t``, or None without a transition."""
    if not has_transition(session):
        return None
    return float(session.weight_at(t))


def transition_window(session):
    """``(start, end)`` seconds of the morph window on the timeline, or None."""
    if not has_transition(session):
        return None
    return tuple(float(x) for x in session.window)


def weight_curve(session, n: int):
    """``[(u, w(u))]`` over the window, for drawing, or None."""
    if not has_transition(session):
        return None
    return session.weight_curve(n)


def transition_file_settings(session):
    """The scene file's ``transition`` object for the session's settings."""
    if not has_transition(session):
        return session.scene.transition
    st = session.settings
    at = "auto" if st.at == "auto" else [file_number(st.at[0]), file_number(st.at[1])]
    out = {"at": at, "length": file_number(st.length), "curve": st.curve}
    if st.time_warp:
        out["time_warp"] = True
    if st.blend != "crossfade":
        out["blend"] = st.blend
    return out


def file_number(x):
    """A number as the scene file writes it: an int when whole, else 6 decimals."""
    x = float(x)
    return int(x) if x.is_integer() else round(x, 6)
