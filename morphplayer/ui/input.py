"""glfw input -> imgui input events.

The window installs :class:`GlfwInput`'s callbacks; each one only queues an
imgui IO event (``io.add_mouse_pos_event``, ``add_mouse_button_event``,
``add_key_event``, ...).  Tests queue the very same events themselves
(:mod:`morphplayer.ui.testing`), so the app code that reacts to input is the
same with or without a window.

Mouse positions are in imgui's display units (glfw window coordinates);
the framebuffer may hold more pixels (HiDPI: ``io.display_framebuffer_scale``).
Files dropped on the window are handed to ``on_drop(paths)``.
"""
from __future__ import annotations

from imgui_bundle import imgui

import glfw


def _key_map() -> dict:
    K = imgui.Key
    m = {
        glfw.KEY_TAB: K.tab, glfw.KEY_BACKSPACE: K.backspace, glfw.KEY_ENTER: K.enter,
        glfw.KEY_ESCAPE: K.escape, glfw.KEY_INSERT: K.insert, glfw.KEY_DELETE: K.delete,
        glfw.KEY_SPACE: K.space, glfw.KEY_LEFT: K.left_arrow, glfw.KEY_RIGHT: K.right_arrow,
        glfw.KEY_UP: K.up_arrow, glfw.KEY_DOWN: K.down_arrow, glfw.KEY_PAGE_UP: K.page_up,
        glfw.KEY_PAGE_DOWN: K.page_down, glfw.KEY_HOME: K.home, glfw.KEY_END: K.end,
        glfw.KEY_KP_ENTER: K.keypad_enter, glfw.KEY_KP_ADD: K.keypad_add,
        glfw.KEY_KP_SUBTRACT: K.keypad_subtract,
        glfw.KEY_LEFT_CONTROL: K.left_ctrl, glfw.KEY_RIGHT_CONTROL: K.right_ctrl,
        glfw.KEY_LEFT_SHIFT: K.left_shift, glfw.KEY_RIGHT_SHIFT: K.right_shift,
        glfw.KEY_LEFT_ALT: K.left_alt, glfw.KEY_RIGHT_ALT: K.right_alt,
        glfw.KEY_LEFT_SUPER: K.left_super, glfw.KEY_RIGHT_SUPER: K.right_super,
        glfw.KEY_APOSTROPHE: K.apostrophe, glfw.KEY_COMMA: K.comma, glfw.KEY_MINUS: K.minus,
        glfw.KEY_PERIOD: K.period, glfw.KEY_SLASH: K.slash, glfw.KEY_SEMICOLON: K.semicolon,
        glfw.KEY_EQUAL: K.equal, glfw.KEY_LEFT_BRACKET: K.left_bracket,
        glfw.KEY_BACKSLASH: K.backslash, glfw.KEY_RIGHT_BRACKET: K.right_bracket,
        glfw.KEY_GRAVE_ACCENT: K.grave_accent,
    }
    for i in range(26):
        m[glfw.KEY_A + i] = getattr(K, chr(ord("a") + i))
    for i in range(10):
        m[glfw.KEY_0 + i] = getattr(K, f"_{i}")
    for i in range(12):
        m[glfw.KEY_F1 + i] = getattr(K, f"f{i + 1}")
    return m


_MODS = {
    "ctrl": (glfw.KEY_LEFT_CONTROL, glfw.KEY_RIGHT_CONTROL),
    "shift": (glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT),
    "alt": (glfw.KEY_LEFT_ALT, glfw.KEY_RIGHT_ALT),
    "super": (glfw.KEY_LEFT_SUPER, glfw.KEY_RIGHT_SUPER),
}


class GlfwInput:
    """Installs glfw callbacks on ``window`` that feed imgui's IO queue."""

    def __init__(self, window, on_drop=None):
        self.window = window
        self.on_drop = on_drop
        self.events = 0            # input events seen (the window loop sleeps while there are none)
        self.keys = _key_map()
        self._mod_of = {k: name for name, ks in _MODS.items() for k in ks}
        glfw.set_key_callback(window, self._key)
        glfw.set_char_callback(window, self._char)
        glfw.set_cursor_pos_callback(window, self._cursor)
        glfw.set_cursor_enter_callback(window, self._enter)
        glfw.set_mouse_button_callback(window, self._button)
        glfw.set_scroll_callback(window, self._scroll)
        glfw.set_window_focus_callback(window, self._focus)
        glfw.set_drop_callback(window, self._drop)

        def get_clip(_ctx):
            s = glfw.get_clipboard_string(window)
            return s.decode("utf-8", "replace") if s else ""

        def set_clip(_ctx, text):
            glfw.set_clipboard_string(window, text)

        pio = imgui.get_platform_io()
        pio.platform_get_clipboard_text_fn = get_clip
        pio.platform_set_clipboard_text_fn = set_clip

    def _key(self, window, key, scancode, action, mods):
        self.events += 1
        if action == glfw.REPEAT:
            # imgui does its own key repeat from held keys; a repeat is not a new press.
            return
        io = imgui.get_io()
        down = action == glfw.PRESS
        name = self._mod_of.get(key)
        if name is not None:
            io.add_key_event(getattr(imgui.Key, f"mod_{name}"), down)
        k = self.keys.get(key)
        if k is not None:
            io.add_key_event(k, down)

    def _char(self, window, codepoint):
        self.events += 1
        if 0 < codepoint < 0x110000:
            imgui.get_io().add_input_character(codepoint)

    def _cursor(self, window, x, y):
        self.events += 1
        imgui.get_io().add_mouse_pos_event(float(x), float(y))

    def _enter(self, window, entered):
        self.events += 1
        if not entered:
            imgui.get_io().add_mouse_pos_event(-3.4e38, -3.4e38)  # imgui's "no mouse"

    def _button(self, window, button, action, mods):
        self.events += 1
        if 0 <= button < 5:
            imgui.get_io().add_mouse_button_event(button, action == glfw.PRESS)

    def _scroll(self, window, dx, dy):
        self.events += 1
        imgui.get_io().add_mouse_wheel_event(float(dx), float(dy))

    def _focus(self, window, focused):
        self.events += 1
        imgui.get_io().add_focus_event(bool(focused))

    def _drop(self, window, paths):
        self.events += 1
        if self.on_drop is not None:
            self.on_drop([str(p) for p in paths])
