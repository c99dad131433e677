"""Fixtures for UI tests: the player UI drawn offscreen (EGL) and driven by
synthetic imgui input events, the same code path as the window."""
from __future__ import annotations

import shutil

import pytest

from morphplayer.resources import assets_dir

DEMO = assets_dir() / "demo.scene.json"


@pytest.fixture(scope="session")
def ui_ctx(gl_ctx):
    """The run's one EGL context (tests/conftest.py)."""
    return gl_ctx


@pytest.fixture
def make_ui(ui_ctx):
    """``make_ui(size=(640, 360), scene=DEMO)`` -> (OffscreenUI, Driver); closed after the test."""
    from morphplayer.ui.offscreen import OffscreenUI
    from morphplayer.ui.testing import Driver
    made = []

    def make(size=(640, 360), scene=DEMO, frames=2):
        ui = OffscreenUI(size, ctx=ui_ctx)
        made.append(ui)
        if scene is not None:
            assert ui.app.open_scene(scene), ui.app.last_error
        ui.step(frames)
        return ui, Driver(ui)
    yield make
    for ui in made:
        ui.close()


@pytest.fixture
def demo_scene():
    if not DEMO.exists():
        pytest.skip(f"built-in scene {DEMO} not found")
    return DEMO


@pytest.fixture
def scene_copy(tmp_path, demo_scene):
    """The demo scene and its assets in a scratch folder (autosave writes beside it)."""
    for p in demo_scene.parent.iterdir():
        if p.is_file() and not p.name.startswith("."):
            shutil.copy(p, tmp_path / p.name)
    return tmp_path / demo_scene.name
