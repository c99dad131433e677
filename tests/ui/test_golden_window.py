"""A golden image of the whole player window (UI + 3D view), drawn offscreen.

The golden is ``tests/golden/ui/<test name>.png``; on a mismatch the wrong
image, the golden and a diff go to ``tests/_failures/``; ``pytest
--update-goldens`` (or MORPHPLAYER_UPDATE_GOLDENS=1) rewrites it.
"""
from pathlib import Path

import pytest

from tests.render.golden import GOLDEN_DIR as GOLDEN_ROOT, Golden, update_requested

GOLDEN_DIR = GOLDEN_ROOT / "ui"   # the one golden tree: tests/golden/, the window under ui/
pytestmark = pytest.mark.usefixtures("demo_scene")


@pytest.fixture
def golden(request):
    return Golden(request.node.name, update_requested(request.config), golden_dir=GOLDEN_DIR)


ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _cwd(monkeypatch):
    monkeypatch.chdir(ROOT)   # paths in the UI are shown relative to it


def _shot(make_ui, dt):
    """The window at ``dt`` seconds after the middle of the morph window."""
    ui, d = make_ui((640, 360), frames=1)
    ui.app.show_timing = False
    s = ui.app.session
    ui.app.session.seek(sum(s.window) / 2 + dt)
    d.frames(3)
    return ui.image()


def test_whole_window(make_ui, golden):
    img = _shot(make_ui, 0.0)
    assert img.shape == (360, 640, 3)
    assert img.std() > 20, "not blank"
    golden.check(img)


def test_golden_catches_a_different_pose(make_ui, golden, request):
    """The tolerance is tight enough that another moment of the clip fails."""
    from morphplayer.render.golden import compare_images, load_png
    ref = Golden("test_whole_window", False, golden_dir=GOLDEN_DIR).path()
    if not ref.exists():
        pytest.skip("no golden yet (run with --update-goldens)")
    other = _shot(make_ui, 0.4)
    assert not compare_images(other, load_png(ref)).ok
