"""The UI's one state: the session it shows, the scene file it came from, and
the session-changed event panels listen to instead of reaching into each
other; and what the UI keeps per session for drawing it (:func:`measures`,
:func:`render_frame`).

A change is either a new session (opened, or rebuilt because a morph's
character changed: ``new`` True) or the same session whose characters
changed in place (a single-clip figure replaced or converted again: ``new``
False).  Listeners run in the order they subscribed, on the UI thread, after
the state holds the new session.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, replace
from pathlib import Path


@dataclass(frozen=True)
class SessionChange:
    """What a session-changed listener gets."""
    session: object          # the session now shown (None: none)
    previous: object         # the one shown before (the same object when ``new`` is False)
    new: bool                # a new session object, else its characters changed in place


class UIState:
    """The session shown, its scene file, and the session-changed event."""

    def __init__(self):
        self.session = None
        self.scene_path: Path | None = None
        self._listeners: list = []

    def on_session_changed(self, listener) -> None:
        """Call ``listener(SessionChange)`` after every change."""
        self._listeners.append(listener)

    def set_session(self, session, path=None) -> None:
        """Show ``session`` (from the scene file ``path``, or None)."""
        previous = self.session
        self.session = session
        self.scene_path = Path(path) if path is not None else None
        self._emit(SessionChange(session, previous, True))

    def characters_changed(self) -> None:
        """The shown session's characters changed in place (meshes, placement)."""
        self._emit(SessionChange(self.session, self.session, False))

    def _emit(self, change: SessionChange) -> None:
        for listener in list(self._listeners):
            listener(change)


# ------------------------------------------------------------- what is drawn
@dataclass(frozen=True)
class Measures:
    """A session's ground height and figure size (ground grid, shadows,
    framing), measured once by :func:`morphplayer.render.session_frames.measure_session`
    (a morph) or placed by the scene (single clips)."""
    ground: float = 0.0
    scale: float = 1.0


# Measured once per session and kept beside it (weakly: a closed session's
# entry goes with it), not written onto the session.
_MEASURES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def measures(session) -> Measures:
    """The session's :class:`Measures` (measured on first use)."""
    m = _MEASURES.get(session)
    if m is None:
        m = remeasure(session)
    return m


def remeasure(session) -> Measures:
    """Measure again (a character's placement or alignment pose changed)."""
    if getattr(session, "is_morph", False):
        from ..render.session_frames import measure_session
        m = Measures(*measure_session(session))
    else:
        m = Measures(float(session.scene.ground_height), float(session.scene.scale))
    _MEASURES[session] = m
    return m


def render_frame(session, handles: dict):
    """The Renderer's :class:`~morphplayer.render.frame.Frame` at the session's current time."""
    return render_frame_at(session, handles, session.time)


def render_frame_at(session, handles: dict, t: float):
    """The Renderer's Frame at time ``t`` (the session's clock is not moved).

    Morph: A's mesh drawn with visibility ``1 - w``, B's with ``w`` and the
    complementary dither (the renderer's dissolve); the skinning matrices
    already carry the session's shrink of one-side parts.  The meta-skeleton
    is added as a skeleton, coloured from A's colour to B's with ``w`` (shown
    when the view shows skeletons, or when a character has no mesh)."""
    if not getattr(session, "is_morph", False):
        from ..render.scene import clip_frames
        f = clip_frames(session, [float(t)])[0]
        return replace(f, characters=[replace(c, handle=handles[c.handle]) for c in f.characters
                                      if c.handle in handles])
    from ..render.session_frames import META_KEY, session_frame
    m = measures(session)
    # Always hand the meta-skeleton over: the view decides whether to show it.
    # A meta-mesh among the handles means the surface morph (the viewport's choice).
    return session_frame(session, t, handles, m.ground, m.scale, skeleton=True,
                         morph="surface" if META_KEY in handles else "dissolve")


def set_align_pose(session, key: str, setting) -> None:
    """A morph character's alignment pose (the session's intent), then measured again."""
    session.set_align_pose(key, setting)
    remeasure(session)
