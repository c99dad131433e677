"""What every panel has: the app it belongs to, a window title, and the
rectangles of the widgets it drew last frame (so tests and scripts can
click them: :mod:`morphplayer.ui.testing`)."""
from __future__ import annotations

import abc

from imgui_bundle import imgui


class Panel(abc.ABC):
    title = "Panel"

    def __init__(self, app):
        self.app = app
        self.rects: dict = {}

    @property
    def session(self):
        return self.app.session

    def begin(self, flags: int = 0) -> bool:
        """``imgui.begin`` of this panel's window (always pair with ``imgui.end``);
        brings the window's tab to the front when the app asked for it."""
        if self.title in self.app.bring_to_front and not self.app.focus_taken:
            # One per frame: a second focus in the same frame would undo the first tab's selection.
            self.app.bring_to_front.discard(self.title)
            self.app.focus_taken = True
            imgui.set_next_window_focus()
        # A docked panel's background is the frame's clear colour (App.frame):
        # imgui would fill each docked window's and dock node's area again,
        # about four screens of blending per frame, the most expensive part of
        # the UI on a software rasteriser.  A floating panel keeps its own.
        docked = getattr(self, "_docked", False)
        if docked:
            imgui.push_style_color(imgui.Col_.window_bg, imgui.ImVec4(0, 0, 0, 0))
        opened, _ = imgui.begin(self.title, None, flags)
        if docked:
            imgui.pop_style_color()
        self._docked = imgui.is_window_docked()
        return opened

    def remember(self, name: str) -> None:
        """Record the last item's rectangle ``(x, y, w, h)`` under ``name``,
        only where it is visible (not clipped by a scrolled list)."""
        if imgui.is_item_visible():
            p, s = imgui.get_item_rect_min(), imgui.get_item_rect_size()
            self.rects[name] = (p.x, p.y, s.x, s.y)
        else:
            self.rects.pop(name, None)

    @abc.abstractmethod
    def draw(self) -> None:
        """Draw the panel's window for this frame (every panel defines it)."""
