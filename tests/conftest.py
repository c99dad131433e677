"""Shared fixtures: real data location, the headless GL context, golden updates."""
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", ROOT.parent / "shared" / "data"))


def data_file(rel: str) -> Path:
    """Path of a real test file under MORPHPLAYER_TEST_DATA, or skip the test."""
    p = DATA / rel
    if not p.exists():
        pytest.skip(f"real test data {p} not found (set MORPHPLAYER_TEST_DATA)")
    return p


@pytest.fixture
def data():
    return data_file


BVH_FILES = ["01_01.bvh", "02_01.bvh", "02_03.bvh", "07_01.bvh", "09_01.bvh", "cmu_12_01_walk.bvh"]
GLB_FILES = ["CesiumMan.glb", "Fox.glb", "RiggedFigure.glb", "RiggedSimple.glb"]


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite the golden images (tests/golden/, the window's under tests/golden/ui/) from the current rendering")


@pytest.fixture(scope="session", autouse=True)
def _surface_cache(tmp_path_factory):
    """The surface-morph correspondence cache in a temporary folder, so the
    suite neither reads a user's cache nor leaves files in it."""
    old = os.environ.get("MORPHPLAYER_CACHE_DIR")
    os.environ["MORPHPLAYER_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("MORPHPLAYER_CACHE_DIR", None)
    else:
        os.environ["MORPHPLAYER_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def gl_ctx():
    """One EGL (Mesa llvmpipe or GPU) context for the whole run; skips with
    the reason (and the packages to install) where EGL is unavailable."""
    from morphplayer.render.context import GLUnavailable, create_headless_context
    try:
        ctx = create_headless_context()
    except GLUnavailable as e:
        pytest.skip(str(e))
    yield ctx
    ctx.release()


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels():
    """The compiled per-frame kernel (core/kernels.py) loaded before any test,
    so each test takes one path, not whichever a background compile had reached
    (the numpy paths are tested against it in tests/core/morph/test_kernels.py)."""
    from morphplayer.core import kernels
    kernels.warm_up(block=True)
    yield
