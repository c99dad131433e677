"""FXAA run only where the figures are (RenderTarget.aa_region): the same
image as FXAA over the whole view, from a vertex bound that holds every
vertex the shader places."""
from __future__ import annotations

import numpy as np

from dataclasses import replace

from morphplayer.render import Camera, CharacterDraw, Frame, RenderTarget
from morphplayer.render.scene import bind_handles
from tests.render.scenes import clip_camera, frames_from_scene, load_scene

from .meshes import bending_cylinder, cylinder_skin
from .scenes import asset

SIZE = (320, 180)


def _rgb(t):
    return np.frombuffer(t.resolve().read(components=3), np.uint8).reshape(SIZE[1], SIZE[0], 3)


def test_vertex_bound_holds_the_shader_vertices(renderer):
    m = bending_cylinder()
    h = renderer.add_character(m)
    gpu = renderer._chars[h.id]
    for deg in (0, 35, 90):
        skin = cylinder_skin(m, deg)
        ours = gpu.bounds(skin)
        gl = renderer.skin_on_gpu(h, skin)  # the vertex shader's own v_world
        assert ours.shape == gl.shape
        assert np.abs(ours - gl).max() < 1e-5 * gpu.size


def test_region_fxaa_equals_whole_view_fxaa(renderer, gl_ctx):
    """The demo morph at several times and a close camera: the region image
    is the whole-view image, pixel for pixel (RGB); and it is smaller than
    the view while the figures are."""
    scene = load_scene(asset("demo.scene.json"))
    handles = {c.key: renderer.add_character(c.mesh) for c in scene.characters if c.mesh is not None}
    rig = clip_camera(scene, SIZE[0] / SIZE[1])
    renderer.settings.show_skeletons = False
    t = RenderTarget(gl_ctx, SIZE, 4, "fxaa")
    try:
        seen = []
        times = [0.0, 1.0, 2.5, 4.0]
        for tt, frame in zip(times, frames_from_scene(scene, times)):
            frame = bind_handles(frame, handles)
            for cam in (rig.at(frame.follow), _close(rig.at(frame.follow))):
                renderer.draw(frame, cam, t)
                region = t.aa_region
                part = _rgb(t).copy()
                t.aa_region = None
                whole = _rgb(t)
                assert np.array_equal(part, whole), (tt, region)
                seen.append(region)
        assert any(r is not None and 0 < r[2] * r[3] < 0.5 * SIZE[0] * SIZE[1] for r in seen), seen
    finally:
        t.release()


def _close(cam):
    """Nearer and from above: figures fill more of the view and reach its edges."""
    return replace(cam, distance=cam.distance * 0.35, pitch_deg=50.0)


def test_no_region_without_a_bound(renderer, gl_ctx):
    """Skeletons drawn, or nothing drawn: the whole view, or no pass at all."""
    m = bending_cylinder()
    h = renderer.add_character(m)
    cam = Camera.framing(np.array([-1.0, 0, -0.5]), np.array([1.0, 2.0, 0.5]), SIZE[0] / SIZE[1])
    t = RenderTarget(gl_ctx, SIZE, 4, "fxaa")
    try:
        renderer.draw(Frame([CharacterDraw(h, cylinder_skin(m, 60))]), cam, t)
        r = t.aa_region
        assert r is not None and r[2] > 0 and r[3] > 0
        renderer.draw(Frame([]), cam, t)
        assert t.aa_region == (0, 0, 0, 0)
        _rgb(t)  # resolves (a copy only)
    finally:
        t.release()
