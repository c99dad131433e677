"""Playback through the UI: synthetic clicks, drags and keys on the offscreen UI."""
import pytest
from imgui_bundle import imgui

from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")


def test_clicking_play_advances_time(make_ui):
    ui, d = make_ui()
    s = ui.app.session
    pb = ui.app.panels["playback"]
    assert not s.playing and s.time == 0.0
    d.click(*center(pb.play_button_rect))
    assert s.playing
    t0 = s.time
    d.frames(30)                                  # 30 frames of 1/60 s
    assert s.time == pytest.approx(t0 + 0.5, abs=1e-6)
    d.click(*center(pb.play_button_rect))         # the same button now pauses
    assert not s.playing
    t1 = s.time
    d.frames(10)
    assert s.time == t1


def test_dragging_the_timeline_seeks(make_ui):
    ui, d = make_ui()
    s = ui.app.session
    x, y, w, h = ui.app.panels["playback"].timeline_rect
    d.drag(x + 0.1 * w, y + h / 2, x + 0.75 * w, y + h / 2)
    assert s.time == pytest.approx(0.75 * s.duration, rel=0.02)
    # A click elsewhere on it seeks too; dragging past the end clamps.
    d.drag(x + 0.5 * w, y + h / 2, x + 2.0 * w, y + h / 2)
    assert s.time == pytest.approx(s.duration)
    assert not s.playing


def test_keys_play_step_and_rewind(make_ui):
    ui, d = make_ui()
    s = ui.app.session
    vx, vy, vw, vh = ui.app.panels["viewport"].rect
    d.move(vx + vw / 2, vy + vh / 2)
    d.key(imgui.Key.space)
    assert s.playing
    d.key(imgui.Key.space)
    assert not s.playing
    t = s.time
    d.key(imgui.Key.right_arrow)
    assert s.time == pytest.approx(t + 1 / s.fps, abs=1e-3) or s.time == pytest.approx(
        round(t * s.fps + 1) / s.fps)
    d.key(imgui.Key.home)
    assert s.time == 0.0


def test_speed_and_loop(make_ui):
    ui, d = make_ui()
    s = ui.app.session
    s.set_speed(2.0)
    s.play()
    d.frames(6)
    assert s.time == pytest.approx(0.2)
    s.set_loop(False)
    s.seek(s.duration - 0.01)
    d.frames(3)
    assert s.time == s.duration and not s.playing
