"""The UI's one state: the session it shows, the scene file it came from, and
the session-changed event panels listen to instead of reaching into each
other.

A change is either a new session (opened, or rebuilt because a morph's
character changed: ``new`` True) or the same session whose characters
changed in place (a single-clip figure replaced or converted again: ``new``
False).  Listeners run in the order they subscribed, on the UI thread, after
the state holds the new session.
"""
from __future__ import annotations

from dataclasses import dataclass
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
