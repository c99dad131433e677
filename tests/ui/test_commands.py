"""``morphplayer view`` (scripted, headless) and ``morphplayer demo`` without a display."""
import numpy as np
import pytest

from morphplayer.cli import main

pytestmark = pytest.mark.usefixtures("demo_scene")


def test_view_headless_screenshot(tmp_path, demo_scene, capsys):
    from PIL import Image
    out = tmp_path / "v.png"
    rc = main(["view", str(demo_scene), "--headless", "--size", "320x180", "--exit-after", "3",
               "--time", "3.4", "--screenshot", str(out), "--timing"])
    assert rc == 0
    img = np.asarray(Image.open(out))
    assert img.shape[:2] == (180, 320) and img.std() > 15
    assert "frame time: median" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--screenshot", "x.png"], "needs --exit-after"),
    (["--exit-after", "2", "--screenshot", "x.jpg"], "PNG"),
    (["--exit-after", "0"], "outside"),
    (["--size", "0x10", "--exit-after", "1"], "outside"),
])
def test_view_bad_arguments_are_one_line_errors(demo_scene, capsys, argv, message):
    rc = main(["view", str(demo_scene), "--headless", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.count("\n") == 1


def test_view_missing_scene(capsys, tmp_path):
    rc = main(["view", str(tmp_path / "nope.scene.json"), "--headless"])
    assert rc == 2 and "no such file" in capsys.readouterr().err


def test_view_one_motion_plays_as_a_preview(tmp_path, demo_scene):
    out = tmp_path / "one.png"
    rc = main(["view", str(demo_scene.parent / "human.bvh"), "--headless", "--size", "320x180",
               "--exit-after", "2", "--screenshot", str(out)])
    assert rc == 0 and out.exists()


def test_demo_without_a_display_captures_headless(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rc = main(["demo", "--size", "160x90", "-o", str(tmp_path / "demo")])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "no display" in captured.err
    assert (tmp_path / "demo" / "demo.mp4").stat().st_size > 1000
    assert (tmp_path / "demo" / "demo.contact.png").exists()
