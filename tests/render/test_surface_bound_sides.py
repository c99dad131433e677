"""The FXAA region's vertex bound of a surface meta-mesh at morph weight 0 or
1 (``SurfaceMeshGPU.bounds(skin, w=...)``, issue 16): the shader then places
every vertex on one side alone (surface_vert.glsl), so the bound is that
side's rows of the two-sided bound, and it still holds every vertex the
shader places."""
from __future__ import annotations

import numpy as np
import pytest

from tests.render.test_surface_gpu import demo  # noqa: F401 - the built-in pair's meta-mesh, a fixture


@pytest.mark.parametrize("w", [0.0, 1.0, 0.4])
def test_bound_at_an_end_weight_is_that_side_alone(renderer, demo, w):
    s, mm = demo
    start, end = s.window
    f = s.evaluate(0.5 * (start + end))
    skin = np.concatenate([f.characters[0].skin, f.characters[1].skin])
    h = renderer.add_meta_mesh(mm)
    gpu_pos = renderer.skin_on_gpu(h, skin, w=w)
    both = renderer.character(h).bounds(skin)
    got = renderer.character(h).bounds(skin, w=np.array([w]))
    V = mm.num_vertices
    want = both[:V] if w <= 0.0 else both[V:] if w >= 1.0 else both
    assert np.array_equal(got, want)
    lo, hi = got.min(axis=0), got.max(axis=0)
    tol = 1e-5 * mm.size   # float32 on the GPU
    assert np.all(gpu_pos >= lo - tol) and np.all(gpu_pos <= hi + tol)
    if w <= 0.0:   # B's own extent is not needed: it reaches past A's (else the test shows nothing)
        assert np.any(both[V:].min(axis=0) < lo - tol) or np.any(both[V:].max(axis=0) > hi + tol)
