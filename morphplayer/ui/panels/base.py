"""What every panel has: the app it belongs to and a window title."""
from __future__ import annotations


class Panel:
    title = "Panel"

    def __init__(self, app):
        self.app = app

    @property
    def session(self):
        return self.app.session

    def draw(self) -> None:  # pragma: no cover - every panel overrides it
        raise NotImplementedError
