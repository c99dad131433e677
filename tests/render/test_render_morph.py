"""`morphplayer render` on a morph scene draws the Session's morph: the dog
before the window, the human after it (what the player window shows)."""
import numpy as np
from PIL import Image

from morphplayer.cli import main
from morphplayer.player.scene import load_session
from morphplayer.resources import assets_dir

SCENE = assets_dir() / "demo.scene.json"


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


def test_contact_sheet_picks_given_frames(tmp_path):
    from morphplayer.render.encode import ContactSheet
    cs = ContactSheet(tmp_path / "s.png", total=100, indices=[5, 50, 50, 99, 100, -1])
    assert cs.indices == [5, 50, 99]          # sorted, unique, in range
    assert ContactSheet(tmp_path / "t.png", total=100, count=5).indices == [0, 25, 50, 74, 99]


def test_morph_contact_sheet_tells_the_story(tmp_path):
    """A morph scene's sheet: 2 frames before the window, 8 through it, 2 after."""
    from morphplayer.render.session_frames import sheet_times
    s = load_session(SCENE)
    start, end = s.window
    t = sheet_times(s)
    assert len(t) == 12 and t == sorted(t)
    assert sum(start <= x <= end for x in t) == 8
    assert all(x < start for x in t[:2]) and all(end < x <= s.duration for x in t[-2:])
    out = tmp_path / "frames"
    assert main(["render", str(SCENE), "-o", str(out), "--size", "160x90", "-q", "--fps", "10"]) == 0
    # 4 x 3 thumbnails of 160x90 with 4-pixel gutters: all 12 picks made it.
    assert Image.open(out / "contact_sheet.png").size == (4 * 164 + 4, 3 * 94 + 4)
