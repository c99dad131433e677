"""Fixtures for render tests: renderers and goldens on the run's one EGL
context (``gl_ctx``, tests/conftest.py, which also declares
``--update-goldens``; ``MORPHPLAYER_UPDATE_GOLDENS=1`` works too)."""
from __future__ import annotations

import numpy as np
import pytest

from .golden import Golden, update_requested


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
