"""A real glfw window under Xvfb: ``morphplayer view SCENE --exit-after 30
--screenshot OUT.png`` opens it, runs 30 frames and saves a screenshot.
Skipped (with the reason) where Xvfb is not installed."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.usefixtures("demo_scene")


@pytest.fixture(scope="module")
def xvfb_display():
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (Debian/Ubuntu: apt-get install xvfb); the offscreen UI "
                    "tests cover the same code without a window")
    r, w = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", "1600x900x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        num = f.readline().strip()
    if not num:
        proc.kill()
        pytest.skip("Xvfb did not start")
    yield f":{num}"
    proc.terminate()
    proc.wait(10)


def _view(display, *args, timeout=120):
    env = dict(os.environ, DISPLAY=display)
    env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run([sys.executable, "-m", "morphplayer", "view", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_view_opens_a_window_and_writes_a_screenshot(xvfb_display, tmp_path):
    from PIL import Image
    out = tmp_path / "shot.png"
    r = _view(xvfb_display, "assets/demo.scene.json", "--exit-after", "30", "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (720, 1280, 3)
    assert img.std() > 20 and len(np.unique(img.reshape(-1, 3), axis=0)) > 500, "not blank"
    # The 3D view (sky, light) and the dark panels are both there.
    assert img[:, 400:900].mean() > img[:, :300].mean() + 40


def test_view_bad_scene_is_one_line_exit_2(xvfb_display, tmp_path):
    bad = tmp_path / "bad.scene.json"
    bad.write_text("{ nope")
    r = _view(xvfb_display, str(bad), "--exit-after", "3")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "not valid JSON" in r.stderr
