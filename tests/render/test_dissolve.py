"""The meta-mesh dissolve: complementary ordered dither, exact per pixel."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from morphplayer.render import Camera, CharacterDraw, Frame, RenderTarget

from .meshes import bending_cylinder, cylinder_skin

SIZE = (192, 108)


def _draw(renderer, gl_ctx, chars, cam):
    t = RenderTarget(gl_ctx, SIZE, aa="none")   # binary coverage: pixels are exactly one surface
    try:
        renderer.draw(Frame(chars), cam, t)
        return np.frombuffer(t.resolve().read(components=3), np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1]
    finally:
        t.release()


@pytest.mark.parametrize("w", [0.1, 0.3, 0.5, 0.77])
def test_complementary_dither_partitions_the_silhouette(renderer, gl_ctx, w):
    renderer.settings.show_ground = False     # shadows would change with w
    m = bending_cylinder()
    a = renderer.add_character(m)
    b = renderer.add_character(replace(m, base_color=np.array([0.2, 0.4, 0.9, 1.0])))
    skin = cylinder_skin(m, 50)
    cam = Camera.framing(np.array([-1.2, 0, -0.5]), np.array([1.2, 2.0, 0.5]), SIZE[0] / SIZE[1])
    bg = _draw(renderer, gl_ctx, [], cam)
    full = _draw(renderer, gl_ctx, [CharacterDraw(a, skin)], cam)
    only_a = _draw(renderer, gl_ctx, [CharacterDraw(a, skin, visibility=1 - w)], cam)
    only_b = _draw(renderer, gl_ctx, [CharacterDraw(b, skin, visibility=w, complement=True)], cam)
    both = _draw(renderer, gl_ctx, [CharacterDraw(a, skin, visibility=1 - w),
                                   CharacterDraw(b, skin, visibility=w, complement=True)], cam)
    both_rev = _draw(renderer, gl_ctx, [CharacterDraw(b, skin, visibility=w, complement=True),
                                       CharacterDraw(a, skin, visibility=1 - w)], cam)
    sil = np.any(full != bg, axis=2)
    ma = np.any(only_a != bg, axis=2)
    mb = np.any(only_b != bg, axis=2)
    assert sil.sum() > 1000
    assert not np.any(ma & mb)                  # never both at one pixel
    assert np.array_equal(ma | mb, sil)         # together exactly the silhouette
    # Drawn together, each pixel is the one surface that owns it, in either
    # draw order (no sorting), and A's pixels are A's solid colour.
    expect = np.where(ma[..., None], only_a, only_b)
    assert np.array_equal(both[sil], expect[sil]) and np.array_equal(both_rev, both)
    assert np.array_equal(only_a[ma], full[ma])
    # The dither gives A a share 1 - w of the silhouette (8x8 pattern, 64 levels).
    assert ma.sum() / sil.sum() == pytest.approx(1 - w, abs=0.03)


def test_visibility_zero_draws_nothing_and_one_draws_all(renderer, gl_ctx):
    renderer.settings.show_ground = False
    m = bending_cylinder()
    a = renderer.add_character(m)
    skin = cylinder_skin(m, 20)
    cam = Camera.framing(np.array([-1.2, 0, -0.5]), np.array([1.2, 2.0, 0.5]), SIZE[0] / SIZE[1])
    bg = _draw(renderer, gl_ctx, [], cam)
    full = _draw(renderer, gl_ctx, [CharacterDraw(a, skin)], cam)
    assert np.array_equal(_draw(renderer, gl_ctx, [CharacterDraw(a, skin, visibility=0.0)], cam), bg)
    assert np.array_equal(_draw(renderer, gl_ctx, [CharacterDraw(a, skin, visibility=1.0, complement=True)], cam), full)


def test_instances_have_their_own_pose_and_visibility(renderer, gl_ctx):
    renderer.settings.show_ground = False
    m = bending_cylinder()
    a = renderer.add_character(m)
    skins = np.stack([cylinder_skin(m, 30, root=(x, 0, 0)) for x in (-1.0, 0.0, 1.0)])
    cam = Camera.framing(np.array([-1.8, 0, -0.5]), np.array([1.8, 2.0, 0.5]), SIZE[0] / SIZE[1])
    inst = _draw(renderer, gl_ctx, [CharacterDraw(a, skins, visibility=np.array([1.0, 0.0, 1.0]))], cam)
    single = _draw(renderer, gl_ctx, [CharacterDraw(a, skins[0]), CharacterDraw(a, skins[2])], cam)
    assert np.array_equal(inst, single)
