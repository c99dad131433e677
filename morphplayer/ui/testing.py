"""Drive the UI with synthetic input, for tests and scripted captures.

The events go into imgui's IO queue exactly as the glfw callbacks put them
(:mod:`morphplayer.ui.input`); a frame is drawn between a move, a press and
a release, as a real mouse would give imgui at least one frame for each.

    with OffscreenUI((640, 360)) as ui:
        d = Driver(ui)
        d.click(*center(ui.app.panels["playback"].play_button_rect))

Widget positions come from the rectangles panels record while drawing
(``Panel.rects``), in display units.
"""
from __future__ import annotations

from imgui_bundle import imgui


def center(rect) -> tuple[float, float]:
    x, y, w, h = rect
    return x + w / 2.0, y + h / 2.0


class Driver:
    """Synthetic mouse and keyboard over an :class:`~morphplayer.ui.offscreen.OffscreenUI`."""

    def __init__(self, ui, dt: float = 1.0 / 60.0):
        self.ui = ui
        self.dt = dt

    @property
    def io(self):
        imgui.set_current_context(self.ui.app._imgui)
        return imgui.get_io()

    def frames(self, n: int = 1) -> None:
        self.ui.step(n, self.dt)

    def move(self, x: float, y: float, frames: int = 1) -> None:
        self.io.add_mouse_pos_event(float(x), float(y))
        self.frames(frames)

    def press(self, button: int = 0) -> None:
        self.io.add_mouse_button_event(button, True)
        self.frames()

    def release(self, button: int = 0) -> None:
        self.io.add_mouse_button_event(button, False)
        self.frames()

    def click(self, x: float, y: float, button: int = 0) -> None:
        self.move(x, y)
        self.press(button)
        self.release(button)

    def double_click(self, x: float, y: float, button: int = 0) -> None:
        self.click(x, y, button)
        self.press(button)
        self.release(button)

    def drag(self, x0: float, y0: float, x1: float, y1: float, steps: int = 6, button: int = 0) -> None:
        self.move(x0, y0)
        self.press(button)
        for k in range(1, steps + 1):
            u = k / steps
            self.move(x0 + (x1 - x0) * u, y0 + (y1 - y0) * u)
        self.release(button)

    def wheel(self, x: float, y: float, steps: float) -> None:
        self.move(x, y)
        self.io.add_mouse_wheel_event(0.0, float(steps))
        self.frames()

    def key(self, key, *, ctrl: bool = False, shift: bool = False) -> None:
        """Press and release ``key`` (an ``imgui.Key``) with modifiers."""
        io = self.io
        mods = [m for m, on in ((imgui.Key.mod_ctrl, ctrl), (imgui.Key.mod_shift, shift)) if on]
        for m in mods:
            io.add_key_event(m, True)
        io.add_key_event(key, True)
        self.frames()
        io = self.io
        io.add_key_event(key, False)
        for m in mods:
            io.add_key_event(m, False)
        self.frames()

    def type(self, text: str) -> None:
        self.io.add_input_characters_utf8(text)
        self.frames()
