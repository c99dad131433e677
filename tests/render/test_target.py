"""Render targets: MSAA / FXAA / none, and the progress bar."""
from __future__ import annotations

import io

import numpy as np

from morphplayer.render import Camera, CharacterDraw, Frame, RenderTarget
from morphplayer.render.capture import Progress
from morphplayer.render.target import is_software

from .meshes import bending_cylinder, cylinder_skin

SIZE = (160, 90)


def _img(renderer, gl_ctx, aa):
    m = bending_cylinder()
    h = renderer.add_character(m)
    cam = Camera.framing(np.array([-1.0, 0, -0.5]), np.array([1.0, 2.0, 0.5]), SIZE[0] / SIZE[1])
    t = RenderTarget(gl_ctx, SIZE, 4, aa)
    try:
        renderer.draw(Frame([CharacterDraw(h, cylinder_skin(m, 60))]), cam, t)
        return np.frombuffer(t.resolve().read(components=3), np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1].astype(int), t.aa
    finally:
        t.release()


def test_antialiasing_modes(renderer, gl_ctx):
    renderer.settings.show_ground = False
    none, _ = _img(renderer, gl_ctx, "none")
    fxaa, _ = _img(renderer, gl_ctx, "fxaa")
    msaa, mode = _img(renderer, gl_ctx, "msaa")
    assert mode == "msaa"                       # llvmpipe has 4x
    # Flat regions are left alone by FXAA: wherever the 3x3 neighbourhood of
    # the aliased image is constant, the FXAA image is identical.
    pad = np.pad(none, ((1, 1), (1, 1), (0, 0)), mode="edge")
    flat = np.ones(none.shape[:2], bool)
    contrast = np.zeros(none.shape[:2], int)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = pad[1 + dy:1 + dy + SIZE[1], 1 + dx:1 + dx + SIZE[0]]
            flat &= np.all(nb == none, axis=2)
            contrast = np.maximum(contrast, np.abs(nb - none).max(axis=2))
    assert flat.mean() > 0.5
    assert np.array_equal(fxaa[flat], none[flat])
    # Both antialiasers soften the silhouette: its hard edges change.
    edge = contrast > 40
    for img in (fxaa, msaa):
        changed = np.any(img != none, axis=2)
        assert edge.sum() > 100 and changed[edge].mean() > 0.3 and changed[flat].mean() < 0.05


def test_auto_is_fxaa_on_software(gl_ctx):
    t = RenderTarget(gl_ctx, (8, 8), 4, "auto")
    try:
        assert t.aa == ("fxaa" if is_software(gl_ctx) else "msaa")
    finally:
        t.release()


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_a_terminal_and_quiet_elsewhere():
    s = _Tty()
    p = Progress(10, stream=s)
    for i in range(1, 11):
        p._last = 0.0 if i == 10 else p._last
        p.update(i)
    p.finish(10)
    out = s.getvalue()
    assert out.startswith("\r[") and out.endswith("10/10 frames" + out.split("10/10 frames")[-1])
    assert "#" * 30 in out and out.endswith("\n")
    plain = io.StringIO()
    q = Progress(5, stream=plain)
    for i in range(1, 6):
        q.update(i)
    q.finish(5)
    assert plain.getvalue().count("\n") == 1 and plain.getvalue().startswith("5/5 frames")
