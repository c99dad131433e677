"""Reusing the last 3D image when nothing that decides it changed
(``Renderer.reuse``, render/frame_key.py, issue 16): the key tells every
input apart, an unknown input type always draws, and a reused image is the
image a fresh draw gives."""
from __future__ import annotations

import numpy as np

from morphplayer.render import Camera, CharacterDraw, Frame, RenderTarget
from morphplayer.render.frame_key import frame_key
from morphplayer.render.renderer import CharacterHandle, RenderSettings

from .meshes import bending_cylinder, cylinder_skin

SIZE = (160, 90)


def test_key_tells_every_input_apart():
    skin = np.tile(np.eye(4), (3, 1, 1))
    h = CharacterHandle(1, "a")

    def key(**kw):
        d = dict(skin=skin, handle=h, vis=1.0, settings=RenderSettings(), cam=(1.0, 2.0))
        d.update(kw)
        return frame_key(d["settings"], d["cam"], CharacterDraw(d["handle"], d["skin"], d["vis"]),
                         handle_type=CharacterHandle)
    base = key()
    assert base is not None and key(skin=skin.copy()) == base        # equal data, another array
    moved = skin.copy()
    moved[2, 0, 3] = np.nextafter(0.0, 1.0)
    assert key(skin=moved) != base                                   # one element, by the least step
    assert key(skin=skin.astype(np.float32)) != base                 # dtype
    assert key(skin=skin.reshape(1, 3, 4, 4)) != base                # shape
    assert key(handle=CharacterHandle(2, "a")) != base
    assert key(vis=np.float64(1.0)) != base and key(vis=0.5) != base
    assert key(settings=RenderSettings(show_ground=False)) != base
    assert key(settings=RenderSettings(extra={"k": 1})) != key(settings=RenderSettings(extra={"k": 2}))
    assert key(cam=(1.0, 2.5)) != base
    assert key(settings=RenderSettings(extra={"f": object()})) is None   # unknown: no key, always drawn
    assert frame_key((1, 2), (3,)) != frame_key((1,), (2, 3))           # no two inputs join alike


def _read(t):
    return np.frombuffer(t.resolve().read(components=3), np.uint8).copy()


def test_reused_image_is_the_fresh_draw(renderer, gl_ctx):
    m = bending_cylinder()
    h = renderer.add_character(m)
    frame = Frame([CharacterDraw(h, cylinder_skin(m, 30, root=(0.0, 0.3, 0.0)))], ground_height=0.0)
    cam = Camera(target=np.array([0.0, 1.0, 0.0]), distance=4.0, yaw_deg=20.0, pitch_deg=15.0)
    t = RenderTarget(gl_ctx, SIZE, 4)
    renderer.draw(frame, cam, t)
    assert not renderer.reused                     # off by default
    renderer.reuse = True
    renderer.draw(frame, cam, t)
    assert not renderer.reused                     # no key yet for this target
    fresh = _read(t)
    renderer.draw(Frame([CharacterDraw(h, cylinder_skin(m, 30, root=(0.0, 0.3, 0.0)))], ground_height=0.0),
                  Camera(target=np.array([0.0, 1.0, 0.0]), distance=4.0, yaw_deg=20.0, pitch_deg=15.0), t)
    assert renderer.reused and np.array_equal(_read(t), fresh)   # equal inputs, new objects
    changes = [
        (frame, Camera(target=np.array([0.0, 1.0, 0.0]), distance=4.0, yaw_deg=21.0, pitch_deg=15.0)),
        (Frame([CharacterDraw(h, cylinder_skin(m, 50, root=(0.0, 0.3, 0.0)))], ground_height=0.0), cam),
        (Frame([CharacterDraw(h, cylinder_skin(m, 30, root=(0.0, 0.3, 0.0)))], ground_height=0.1), cam),
    ]
    for f, c in changes:
        renderer.draw(frame, cam, t)
        before = _read(t)
        renderer.draw(f, c, t)
        assert not renderer.reused and not np.array_equal(_read(t), before)
    renderer.draw(frame, cam, t)
    renderer.settings.show_ground = False
    renderer.draw(frame, cam, t)
    assert not renderer.reused
    renderer.settings.show_ground = True
    renderer.draw(frame, cam, t)
    assert not renderer.reused and np.array_equal(_read(t), fresh)
    other = RenderTarget(gl_ctx, SIZE, 4)            # another target: drawn, not reused
    renderer.draw(frame, cam, other)
    assert not renderer.reused and np.array_equal(_read(other), fresh)
    renderer.add_character(m)                        # the renderer's characters changed
    renderer.draw(frame, cam, t)
    assert not renderer.reused
    t.release(), other.release()
