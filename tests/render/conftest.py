"""Fixtures for render tests: one EGL context per session, renderers, goldens.

``--update-goldens`` is declared here and, since pytest reads options only
from conftest files at the root of a run, also in tests/conftest.py (when
the lead adds it there); ``MORPHPLAYER_UPDATE_GOLDENS=1`` works either way.
"""
from __future__ import annotations

import numpy as np
import pytest

from .golden import Golden, update_requested


def pytest_addoption(parser):
    try:
        parser.addoption("--update-goldens", action="store_true", default=False,
                         help="rewrite tests/golden/*.png from the current rendering")
    except ValueError:
        pass  # already declared by the root conftest


@pytest.fixture(scope="session")
def gl_ctx():
    from morphplayer.render.context import GLUnavailable, create_headless_context
    try:
        ctx = create_headless_context()
    except GLUnavailable as e:
        pytest.skip(str(e))
    yield ctx
    ctx.release()


@pytest.fixture
def renderer(gl_ctx):
    from morphplayer.render import Renderer
    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.fixture
def golden(request):
    return Golden(request.node.name, update_requested(request.config))


@pytest.fixture
def snapshot(gl_ctx):
    """``snapshot(renderer, frame, camera, size=(320, 180), samples=4) -> (H, W, 3) uint8``."""
    from morphplayer.render import RenderTarget
    targets = []

    def shoot(renderer, frame, camera, size=(320, 180), samples=4):
        t = RenderTarget(gl_ctx, size, samples)
        targets.append(t)
        renderer.draw(frame, camera, t)
        data = t.resolve().read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(size[1], size[0], 3)[::-1].copy()
    yield shoot
    for t in targets:
        t.release()
