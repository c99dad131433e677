"""The cached background (render/ground.py ``Ground.sky_cache``, issue 16):
the view filled from a sky (and far ground band) image kept between frames
gives the bytes of the passes it replaces, and the image is redrawn exactly
when it changes (the camera's rotation, field of view, height, the target's
size, the colours), not when the camera only moves along the ground (a
camera following a walking figure)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from morphplayer.render import Camera, RenderTarget
from morphplayer.render.scene import bind_handles
from tests.render.scenes import asset, frames_from_scene, load_scene


@pytest.fixture
def walk(renderer):
    scene = load_scene(f"{asset('human.glb')}#Walk")
    handles = {c.key: renderer.add_character(c.mesh) for c in scene.characters if c.mesh is not None}
    return bind_handles(frames_from_scene(scene, [0.7])[0], handles)


def _draw(renderer, gl_ctx, frame, cam, size=(320, 180), cached=True, targets={}, clip_sky=False):
    """The drawn image (before FXAA: RGBA, alpha included) of ``frame``;
    uncached, the full-screen sky pass (``clip_sky`` False: the program the
    cache is drawn with) or the sky clipped to its pixels (the default)."""
    t = targets.get(size)
    if t is None:
        t = targets[size] = RenderTarget(gl_ctx, size, aa="fxaa")
    renderer.ground.sky_cache = cached
    renderer.ground.clip_sky = clip_sky
    try:
        renderer.draw(frame, cam, t)
    finally:
        renderer.ground.clip_sky = True
    return np.frombuffer(t.fbo.read(components=4, alignment=1), np.uint8).reshape(size[1], size[0], 4)


def _cam(pitch=20.0, yaw=35.0, target=(0.0, 0.9, 0.0), fov=35.0):
    return Camera(target=np.array(target), distance=3.5, yaw_deg=yaw, pitch_deg=pitch, fov_y_deg=fov)


@pytest.mark.parametrize("pitch", [3.0, 15.0, 40.0, 75.0])
def test_cached_sky_is_the_sky_pass_byte_for_byte(renderer, gl_ctx, walk, pitch):
    cam = _cam(pitch)
    want = _draw(renderer, gl_ctx, walk, cam, cached=False)
    n = renderer.ground.sky_redraws
    assert np.array_equal(_draw(renderer, gl_ctx, walk, cam, cached=True), want)   # a new key: the passes
    assert renderer.ground.sky_redraws == n
    got = _draw(renderer, gl_ctx, walk, cam, cached=True)                          # the same again: cached
    assert renderer.ground.sky_redraws == n + 1
    sky = want[..., 3] == 0
    assert 0.05 < sky.mean() < 1.0          # sky and ground both in view (alpha 0), and a figure
    assert np.array_equal(got, want), (got != want).any(axis=2).sum()
    # Against the clipped sky (the player's path before): another program
    # of the same shader, whose pixels llvmpipe rounds apart by 1/255 on a
    # few pixels (measured: 2 of 57,600 at pitch 15, none at 3, 40, 75).
    clipped = _draw(renderer, gl_ctx, walk, cam, cached=False, clip_sky=True)
    d = np.abs(got.astype(int) - clipped.astype(int)).max(axis=2)
    assert d.max() <= 1 and (d > 0).mean() <= 1e-3, ((d > 0).sum(), d.max())


def test_cached_sky_without_ground(renderer, gl_ctx, walk):
    renderer.settings.show_ground = False
    try:
        cam = _cam(-30.0)                   # looking up: sky only
        want = _draw(renderer, gl_ctx, walk, cam, cached=False)
        n = renderer.ground.sky_redraws
        _draw(renderer, gl_ctx, walk, cam, cached=True)
        got = _draw(renderer, gl_ctx, walk, cam, cached=True)
        assert renderer.ground.sky_redraws == n + 1
    finally:
        renderer.settings.show_ground = True
    assert np.array_equal(got, want)


def test_sky_redrawn_on_rotation_fov_size_not_on_translation(renderer, gl_ctx, walk):
    g = renderer.ground
    seen = []

    def check(cam, size=(320, 180)):
        _draw(renderer, gl_ctx, walk, cam, size, cached=True)    # a new key is drawn from the second frame
        got = _draw(renderer, gl_ctx, walk, cam, size, cached=True)
        want = _draw(renderer, gl_ctx, walk, cam, size, cached=False)
        assert np.array_equal(got, want), (got != want).any(axis=2).sum()
        seen.append(g.sky_redraws)

    check(_cam())
    for x in (0.37, 1.9, -4.25, 13.0):       # a camera following a walk (in x, z): moved, not turned
        check(_cam(target=(x, 0.9, 0.3 * x)))
    assert seen == [seen[0]] * 5, seen
    check(_cam(yaw=36.0))                    # turned
    check(_cam(pitch=21.0, yaw=36.0))
    check(_cam(pitch=21.0, yaw=36.0, fov=50.0))
    check(_cam(pitch=21.0, yaw=36.0, fov=50.0), size=(200, 150))
    assert np.all(np.diff(seen[4:]) == 1), seen
    g.sky_cache = True
    s2 = replace(renderer.settings, zenith=(0.2, 0.3, 0.9))
    renderer.settings = s2
    check(_cam(pitch=21.0, yaw=36.0, fov=50.0), size=(200, 150))   # another sky colour
    assert seen[-1] == seen[-2] + 1
    check(_cam(pitch=21.0, yaw=36.0, fov=50.0, target=(13.0, 1.2, 3.9)), size=(200, 150))
    assert seen[-1] == seen[-2] + 1, seen     # raised: the band past the fog's end moves on screen


def test_an_orbiting_camera_draws_no_sky_image(renderer, gl_ctx, walk):
    """A key that changes every frame (the camera turning) never pays for
    the image: each frame draws the passes, the same bytes."""
    g = renderer.ground
    n = g.sky_redraws
    for yaw in (10.0, 11.0, 12.0, 13.0):
        got = _draw(renderer, gl_ctx, walk, _cam(yaw=yaw), cached=True)
        assert np.array_equal(got, _draw(renderer, gl_ctx, walk, _cam(yaw=yaw), cached=False, clip_sky=True))
    assert g.sky_redraws == n


@pytest.mark.parametrize("pitch", [3.0, 14.0])
def test_cached_depth_is_the_passes_depth(renderer, gl_ctx, pitch):
    """The depth the figures are tested against, from the image: 1 on the
    sky's pixels exactly where the passes leave 1, the band's the plane's
    to float rounding (the same plane rasterised from the origin)."""
    from morphplayer.render import Frame
    size = (320, 180)
    t = RenderTarget(gl_ctx, size, aa="fxaa")
    dt = gl_ctx.depth_texture(size)
    fbo = gl_ctx.framebuffer([t.texture], dt)
    cam = _cam(pitch, target=(2.5, 0.9, -1.0))
    try:
        depth = []
        for cached in (False, True, True):
            renderer.ground.sky_cache = cached
            renderer.draw(Frame([]), cam, fbo)
            depth.append(np.frombuffer(dt.read(), "f4").reshape(size[::-1]).copy())
    finally:
        fbo.release(), dt.release(), t.release()
    want, first, got = depth
    assert np.array_equal(first, want)                    # a new key: the passes
    assert (want == 1.0).mean() > 0.05 and (want < 1.0).mean() > 0.3
    assert np.array_equal(got == 1.0, want == 1.0)
    assert np.abs(got - want).max() <= 1e-6
