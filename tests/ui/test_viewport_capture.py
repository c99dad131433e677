"""The 3D view's mouse camera, view options, and capture (PNG, MP4)."""
import numpy as np
import pytest
from imgui_bundle import imgui

from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")


def test_mouse_orbits_pans_and_zooms_the_view(make_ui):
    ui, d = make_ui()
    cam = ui.app.camera
    ui.app.camera.set_follow(False)
    x, y = center(ui.app.panels["viewport"].rect)
    yaw, dist = cam.camera.yaw_deg, cam.camera.distance
    before = ui.image()
    d.drag(x, y, x + 60, y)
    assert cam.camera.yaw_deg != pytest.approx(yaw)
    d.frames()
    assert np.abs(ui.image().astype(int) - before).mean() > 1.0, "the picture changed"
    target = cam.camera.target.copy()
    d.drag(x, y, x + 30, y + 10, button=1)          # right drag pans
    assert not np.allclose(cam.camera.target, target)
    d.wheel(x, y, 2)
    assert cam.camera.distance < dist
    d.key(imgui.Key.f)                               # F frames everything again
    assert cam.camera.distance > 0


def test_a_drag_on_a_panel_does_not_move_the_camera(make_ui):
    ui, d = make_ui()
    cam = ui.app.camera
    yaw = cam.camera.yaw_deg
    x, y, w, h = ui.app.panels["playback"].timeline_rect
    d.drag(x + 5, y + h / 2, x + 80, y + h / 2)
    assert cam.camera.yaw_deg == yaw


def test_show_skeletons_only(make_ui):
    ui, d = make_ui((960, 540))
    ui.app.bring_to_front.add("Characters")
    d.frames(2)
    panel = ui.app.panels["characters"]
    d.click(*center(panel.rects["show:skeleton"]))
    st = ui.app.renderer.settings
    assert st.show_skeletons and not st.show_meshes


def test_screenshot_of_the_3d_view(make_ui, tmp_path):
    from PIL import Image
    ui, d = make_ui()
    out = tmp_path / "view.png"
    assert ui.app.panels["capture"].screenshot(out)
    ui.app.jobs.wait()
    img = np.asarray(Image.open(out))
    assert img.shape[:2] == ui.app.panels["viewport"].target.size[::-1]
    assert img.std() > 10


def test_screenshot_of_the_whole_window(make_ui, tmp_path):
    from PIL import Image
    ui, d = make_ui()
    cap = ui.app.panels["capture"]
    cap.whole_window = True
    out = tmp_path / "window.png"
    assert cap.screenshot(out)
    d.frames(1)
    ui.app.jobs.wait()
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (360, 640, 3)
    assert np.abs(img.astype(int) - ui.image()).mean() < 3


def test_record_mp4_in_the_background_with_progress(make_ui, tmp_path):
    ui, d = make_ui()
    s = ui.app.session
    cap = ui.app.panels["capture"]
    cap.size, cap.fps = [160, 90], 10.0
    out = tmp_path / "clip.mp4"
    t = s.time
    assert cap.record(out)
    rec = cap.recording
    seen = []
    for _ in range(400):
        d.frames(1)
        if cap.recording is None:
            break
        seen.append(rec.progress)
    ui.app.jobs.wait()
    d.frames(1)
    assert cap.recording is None and out.exists(), ui.app.last_error
    assert s.time == t, "the player's clock is not touched"
    assert seen == sorted(seen)
    import imageio_ffmpeg
    n, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == rec.total == int(round(s.duration * 10)) + 1


def test_cancelled_recording_leaves_no_file(make_ui, tmp_path):
    ui, d = make_ui()
    cap = ui.app.panels["capture"]
    cap.size, cap.fps = [160, 90], 30.0
    out = tmp_path / "clip.mp4"
    assert cap.record(out)
    d.frames(1)
    cap.cancel()
    d.frames(2)
    assert cap.recording is None and not out.exists()
    assert [p for p in tmp_path.iterdir()] == []


def test_bad_capture_input_is_reported(make_ui, tmp_path):
    ui, _ = make_ui()
    cap = ui.app.panels["capture"]
    assert not cap.record(tmp_path / "x.avi")
    assert ".mp4" in ui.app.last_error
    cap.size = [0, 100]
    assert not cap.record(tmp_path / "x.mp4")
    assert "0x100" in ui.app.last_error
    assert not cap.screenshot(tmp_path / "x.jpg")


def test_hidpi_framebuffer_has_twice_the_pixels(ui_ctx, demo_scene):
    from morphplayer.ui.offscreen import OffscreenUI
    from morphplayer.ui.testing import Driver
    with OffscreenUI((480, 270), scale=2.0, ctx=ui_ctx) as ui:
        assert ui.app.open_scene(demo_scene)
        ui.step(3)
        img = ui.image()
        assert img.shape == (540, 960, 3)
        view = ui.app.panels["viewport"]
        x, y, w, h = view.rect
        assert view.target.size == (int(w * 2), int(h * 2))     # the 3D view renders at full resolution
        # Input stays in display units: a click on Play (display coordinates) works.
        from morphplayer.ui.testing import center
        Driver(ui).click(*center(ui.app.panels["playback"].play_button_rect))
        assert ui.app.session.playing


def test_morph_choice_surface_or_dissolve(make_ui):
    """The view draws the surface meta-mesh by default (both characters have
    meshes) and the two dithered meshes when Dissolve is chosen; the picture
    differs half-way through the window."""
    from morphplayer.render.session_frames import META_KEY
    ui, d = make_ui()
    view = ui.app.panels["viewport"]
    s = ui.app.session
    s.seek(sum(s.window) / 2)
    d.frames(2)
    assert view.morph_kind() == "surface" and META_KEY in view.handles
    f = view.last_frame
    assert len(f.characters) == 1 and f.characters[0].morph == pytest.approx(s.weight_at(s.time))
    surface = ui.image()
    view.morph = "dissolve"
    d.frames(2)
    assert META_KEY not in view.handles and len(view.last_frame.characters) == 2
    assert np.abs(ui.image().astype(int) - surface).mean() > 0.05
