"""The UI layer kept between frames (ImguiRenderer.render with a background):
every frame is, byte for byte, the frame drawn from scratch, while only the
changed rectangles are redrawn."""
import numpy as np
import pytest
from imgui_bundle import imgui

from morphplayer.ui import style

pytestmark = pytest.mark.usefixtures("demo_scene")


@pytest.fixture
def checked(make_ui, ui_ctx):
    """An OffscreenUI whose every UI draw is compared with the same draw data
    drawn from scratch (cache off) into a second framebuffer."""
    ui, d = make_ui((640, 360), frames=2)
    ui.app.show_timing = False
    gui = ui.app.gui
    tex = ui_ctx.texture(ui.pixels, 4)
    ref = ui_ctx.framebuffer([tex])
    orig = gui.render
    log = []

    def render(draw_data, fb, background=None):
        gui.cache = True
        orig(draw_data, fb, background=background)
        damaged = gui.damaged
        gui.cache = False
        orig(draw_data, ref, background=background)
        gui.cache = True
        log.append((fb.read(components=4) == ref.read(components=4), damaged))
    gui.render = render
    yield ui, d, log
    gui.render = orig
    ref.release()
    tex.release()


def _area(rects):
    return sum((r[2] - r[0]) * (r[3] - r[1]) for r in rects)


def test_playing_redraws_a_part_and_matches_a_full_redraw(checked):
    ui, d, log = checked
    ui.app.session.play()
    d.frames(12)
    assert all(same for same, _ in log), [k for k, (same, _) in enumerate(log) if not same]
    partial = [r for _, r in log[2:] if r is not None]
    assert len(partial) >= 8, "the layer is kept while playing"
    w, h = ui.pixels
    # the 3D view and the playback strip, not the panels
    assert all(0 < _area(r) < 0.5 * w * h for r in partial), partial


def test_input_over_panels_matches_a_full_redraw(checked):
    ui, d, log = checked
    w, h = ui.size
    d.move(0.1 * w, 0.5 * h, frames=2)           # hover the left panels
    d.click(0.9 * w, 0.3 * h)                    # something on the right
    d.move(0.5 * w, 0.4 * h, frames=2)           # over the 3D view
    d.drag(0.5 * w, 0.4 * h, 0.55 * w, 0.45 * h)   # orbit the camera
    ui.app.session.seek(1.0)
    d.frames(2)
    assert log and all(same for same, _ in log), [k for k, (same, _) in enumerate(log) if not same]


def test_a_stale_layer_would_be_caught(make_ui, monkeypatch):
    """The comparison can fail: with the damage forced empty, a frame whose
    playback moved differs from the same frame drawn from scratch."""
    ui, d = make_ui((640, 360), frames=2)
    ui.app.show_timing = False
    gui = ui.app.gui
    monkeypatch.setattr(gui._damage, "update", lambda *a, **k: [])
    ui.app.session.play()
    d.frames(3)
    stale = ui.image()
    gui.cache = False
    gui.render(imgui.get_draw_data(), ui.fbo, background=style.WINDOW_BG)   # the last frame's draw data
    assert not np.array_equal(stale, ui.image())
