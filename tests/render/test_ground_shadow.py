"""Blob shadows as a second pass over the drawn ground (render/ground.py):
the pass covers the blobs' footprint only, darkens the ground there and
changes no other pixel."""
from __future__ import annotations

import numpy as np

from morphplayer.render import Camera, CharacterDraw, Frame
from morphplayer.render.ground import SHADOW_RES, shadow_footprint

from .meshes import bending_cylinder, cylinder_skin

SIZE = (320, 180)


def test_footprint_holds_every_blob_disc():
    rng = np.random.default_rng(5)
    rect = (-2.0, -3.0, 1 / 4.0, 1 / 6.0)           # x in -2..2, z in -3..3
    tw, td = 4.0 / SHADOW_RES, 6.0 / SHADOW_RES
    for _ in range(20):
        b = np.c_[rng.uniform(-1.5, 1.5, (30, 2)), rng.uniform(0.01, 0.4, 30), rng.uniform(0, 1, 30)]
        x0, z0, x1, z1 = shadow_footprint(b, rect)
        assert np.all(b[:, 0] - b[:, 2] - tw >= x0 - 1e-12) and np.all(b[:, 0] + b[:, 2] + tw <= x1 + 1e-12)
        assert np.all(b[:, 1] - b[:, 2] - td >= z0 - 1e-12) and np.all(b[:, 1] + b[:, 2] + td <= z1 + 1e-12)
        # tight: some disc (plus a texel) touches each side
        assert np.isclose(x0, (b[:, 0] - b[:, 2]).min() - tw) and np.isclose(z1, (b[:, 1] + b[:, 2]).max() + td)
    # clamped to the texture's rectangle; nothing left: None
    assert shadow_footprint(np.array([[1.9, 0.0, 0.5, 1.0]]), rect)[2] == 2.0
    assert shadow_footprint(np.zeros((0, 4)), rect) is None
    assert shadow_footprint(np.array([[9.0, 0.0, 0.5, 1.0]]), rect) is None


def _screen_box(vp, quad, y, size):
    """Pixel box (x0, y0, x1, y1), top row first, of the ground quad's corners."""
    x0, z0, x1, z1 = quad
    c = np.array([[x, y, z, 1.0] for x in (x0, x1) for z in (z0, z1)]) @ np.asarray(vp).T
    ndc = c[:, :2] / c[:, 3:]
    px = (ndc * 0.5 + 0.5) * size
    return px[:, 0].min(), size[1] - px[:, 1].max(), px[:, 0].max(), size[1] - px[:, 1].min()


def test_shadow_darkens_only_its_footprint(renderer, snapshot):
    m = bending_cylinder()
    h = renderer.add_character(m)
    frame = Frame([CharacterDraw(h, cylinder_skin(m, 60, root=(0.0, 0.3, 0.0)))], ground_height=0.0)
    cam = Camera.framing(np.array([-1.5, 0.0, -1.5]), np.array([1.5, 2.5, 1.5]), SIZE[0] / SIZE[1], pitch_deg=35.0)
    lit = snapshot(renderer, frame, cam, SIZE, 0).astype(int)
    quad = renderer.ground.footprint
    assert quad is not None
    renderer.settings.shadows = False
    unlit = snapshot(renderer, frame, cam, SIZE, 0).astype(int)
    assert renderer.ground.footprint is None
    d = unlit - lit
    changed = np.argwhere(np.abs(d).max(-1) > 0)
    assert len(changed) > 100                               # a visible shadow
    assert d.min() >= -1                                    # it only darkens (8-bit rounding aside)
    assert d.max() > 40                                     # under the figure, clearly
    x0, y0, x1, y1 = _screen_box(cam.view_projection(SIZE[0] / SIZE[1]), quad, 0.0, SIZE)
    ys, xs = changed[:, 0], changed[:, 1]
    assert xs.min() >= np.floor(x0) - 1 and xs.max() <= np.ceil(x1) + 1
    assert ys.min() >= np.floor(y0) - 1 and ys.max() <= np.ceil(y1) + 1
