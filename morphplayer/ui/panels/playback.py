"""Playback: play/pause, step, speed, loop, and the timeline.

The timeline spans the session's duration; the transition window is drawn
on it (a band, with the weight curve inside; the foot contacts the morph
plants as thin bars, one row per foot), and clicking or dragging on it
seeks.  Keys: space play/pause, left/right step one frame, Home rewind.
"""
from __future__ import annotations

from imgui_bundle import imgui

from .. import style, transition_query
from ...player import protocol
from .base import Panel

SPEEDS = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 4.0]


class PlaybackPanel(Panel):
    title = "Playback"

    def __init__(self, app):
        super().__init__(app)
        self.timeline_rect = (0.0, 0.0, 1.0, 1.0)   # x, y, w, h (display units), for tests
        self.play_button_rect = (0.0, 0.0, 1.0, 1.0)
        self.scrubbing = False

    def draw(self) -> None:
        if self.begin():
            s = self.session
            if s is None:
                imgui.text_disabled("Open a scene to play it.")
            else:
                self._controls(s)
                self._timeline(s)
        imgui.end()

    # ------------------------------------------------------------ controls
    def _controls(self, s) -> None:
        app = self.app
        if imgui.button("|<"):
            app.guarded("rewind", s.seek, 0.0)
        _tip("Rewind (Home)")
        imgui.same_line()
        if imgui.button("<"):
            app.guarded("step", s.step, -1)
        _tip("Step one frame back (Left)")
        imgui.same_line()
        label = "Pause" if s.playing else "Play"
        p = imgui.get_cursor_screen_pos()
        if imgui.button(f"{label}##play", imgui.ImVec2(64 * app.scale, 0)):
            app.guarded(label.lower(), s.pause if s.playing else s.play)
        sz = imgui.get_item_rect_size()
        self.play_button_rect = (p.x, p.y, sz.x, sz.y)
        _tip("Play / pause (Space)")
        imgui.same_line()
        if imgui.button(">"):
            app.guarded("step", s.step, 1)
        _tip("Step one frame (Right)")
        imgui.same_line()
        imgui.set_next_item_width(110 * app.scale)
        speed = float(s.speed)
        changed, speed = imgui.slider_float("speed", speed, 0.05, 4.0, "%.2fx",
                                            imgui.SliderFlags_.logarithmic)
        if changed:
            app.guarded("speed", s.set_speed, speed)
        _tip("Playback speed (double-click to type a value)")
        imgui.same_line()
        changed, loop = imgui.checkbox("loop", bool(s.loop))
        if changed:
            app.guarded("loop", s.set_loop, loop)
        imgui.same_line()
        t, d = float(s.time), float(s.duration)
        fps = protocol.frame_rate(s)
        imgui.text(f"  {t:6.2f} / {d:.2f} s   frame {int(round(t * fps))}")
        w = transition_query.weight_at(s, t)
        if w is not None:
            imgui.same_line()
            imgui.text_colored(imgui.ImVec4(*style.WARN), f"  w = {w:.2f}")

    # ------------------------------------------------------------ timeline
    def _timeline(self, s) -> None:
        app = self.app
        avail = imgui.get_content_region_avail()
        h = max(min(avail.y, 56.0 * app.scale), 24.0 * app.scale)
        w = max(avail.x, 10.0)
        p = imgui.get_cursor_screen_pos()
        self.timeline_rect = (p.x, p.y, w, h)
        imgui.invisible_button("##timeline", imgui.ImVec2(w, h))
        d = max(float(s.duration), 1e-6)
        active = imgui.is_item_active()
        if active:
            mx = imgui.get_io().mouse_pos.x
            t = min(max((mx - p.x) / w, 0.0), 1.0) * d
            app.guarded("seek", s.seek, t)
        self.scrubbing = active
        dl = imgui.get_window_draw_list()
        col = lambda c: imgui.get_color_u32(imgui.ImVec4(*c))  # noqa: E731
        x0, y0, x1, y1 = p.x, p.y, p.x + w, p.y + h
        dl.add_rect_filled(imgui.ImVec2(x0, y0), imgui.ImVec2(x1, y1), col((0.16, 0.17, 0.19, 1)), 3.0)
        # The transition window and its weight curve.
        win = transition_query.transition_window(s)
        if win is not None:
            a, b = (min(max(v / d, 0.0), 1.0) for v in win)
            wx0, wx1 = x0 + a * w, x0 + b * w
            dl.add_rect_filled(imgui.ImVec2(wx0, y0), imgui.ImVec2(wx1, y1), col(style.WINDOW_COLOR))
            curve = transition_query.weight_curve(s, 48)
            if curve is not None:
                pts = [imgui.ImVec2(wx0 + u * (wx1 - wx0), y1 - 3 - v * (h - 6)) for u, v in curve]
                for q0, q1 in zip(pts[:-1], pts[1:]):
                    dl.add_line(q0, q1, col(style.A_COLOR), 1.5)
            dl.add_text(imgui.ImVec2(wx0 + 3, y0 + 2), col((1, 1, 1, 0.75)), "morph")
        # Foot contacts the morph plants (a thin bar per planted foot and run).
        track = s.contact_track() if getattr(s, "contacts", False) else None
        if track is not None:
            rows = max((r for *_, r in track.spans), default=0) + 1
            bh = max(2.0, min(3.0 * app.scale, (h - 8) / max(rows, 1)))
            for t0, t1, r in track.spans:
                cx0, cx1 = x0 + min(max(t0 / d, 0.0), 1.0) * w, x0 + min(max(t1 / d, 0.0), 1.0) * w
                cy = y0 + 2 + r * bh
                dl.add_rect_filled(imgui.ImVec2(cx0, cy), imgui.ImVec2(max(cx1, cx0 + 1), cy + bh - 1),
                                   col(style.CONTACT_COLOR))
        # Ticks every second (or coarser on long clips).
        step = 1.0 if d <= 20 else 5.0 if d <= 100 else 30.0
        k = 0
        while k * step <= d + 1e-9:
            x = x0 + (k * step / d) * w
            dl.add_line(imgui.ImVec2(x, y1 - 6), imgui.ImVec2(x, y1), col((0.6, 0.6, 0.65, 0.8)), 1.0)
            k += 1
        # Playhead.
        x = x0 + min(max(float(s.time) / d, 0.0), 1.0) * w
        dl.add_line(imgui.ImVec2(x, y0), imgui.ImVec2(x, y1), col((1, 1, 1, 0.95)), 2.0)
        dl.add_triangle_filled(imgui.ImVec2(x - 5, y0), imgui.ImVec2(x + 5, y0), imgui.ImVec2(x, y0 + 6),
                               col((1, 1, 1, 0.95)))
        if imgui.is_item_hovered():
            mx = imgui.get_io().mouse_pos.x
            imgui.set_tooltip(f"{min(max((mx - x0) / w, 0.0), 1.0) * d:.2f} s")

    # ------------------------------------------------------------ keyboard
    def shortcuts(self) -> None:
        s = self.session
        if s is None:
            return
        K, app = imgui.Key, self.app
        if imgui.is_key_pressed(K.space, False):
            app.guarded("play", s.pause if s.playing else s.play)
        if imgui.is_key_pressed(K.right_arrow, True):
            app.guarded("step", s.step, 1)
        if imgui.is_key_pressed(K.left_arrow, True):
            app.guarded("step", s.step, -1)
        if imgui.is_key_pressed(K.home, False):
            app.guarded("rewind", s.seek, 0.0)


def _tip(text: str) -> None:
    if imgui.is_item_hovered(imgui.HoveredFlags_.delay_normal):
        imgui.set_tooltip(text)
