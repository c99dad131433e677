"""`morphplayer render` on a morph scene draws the Session's morph: the dog
before the window, the human after it (what the player window shows)."""
import numpy as np
from PIL import Image

from morphplayer.cli import main
from morphplayer.player.scene import load_session
from tests.conftest import ROOT

SCENE = ROOT / "assets" / "demo.scene.json"


def _warm(img):
    """Share of warm pixels: the tan dog (sky, ground and human are not warm)."""
    a = np.asarray(img, np.float64)[..., :3] / 255.0
    return float(np.mean(a[..., 0] - a[..., 2] > 0.15))


def _cool_dark(img):
    """Share of cool, darker-than-sky pixels: the blue-grey human."""
    a = np.asarray(img, np.float64)[..., :3] / 255.0
    return float(np.mean((a[..., 2] - a[..., 0] > 0.05) & (a.mean(-1) < 0.6)))


def test_render_scene_shows_the_morph(tmp_path):
    s = load_session(SCENE)
    _, end = s.window
    after = min(end + 1.0, s.duration)
    out = tmp_path / "frames"
    # Two frames: t = 0 (before the window) and t = after (fps chosen to land there).
    fps = 1.0 / after
    args = ["render", str(SCENE), "-o", str(out), "--size", "320x180", "--frames", "2", "--fps", str(fps),
            "--no-contact-sheet", "-q"]
    assert main(args) == 0
    f0 = Image.open(out / "frame_00000.png")
    f1 = Image.open(out / "frame_00001.png")
    # Frame 0 (t=0, before the window): dog pixels, no human pixels.
    assert _warm(f0) > 0.003 and _cool_dark(f0) < 0.1 * _warm(f0)
    # Frame 1 (t = after, past the window end): the human alone.
    t1 = 1.0 / fps
    assert t1 > end
    assert _cool_dark(f1) > 0.003 and _warm(f1) == 0.0
