"""Sky and ground as two clipped passes (render/ground.py, issue 16) give the
pixels of the single full-screen pass they replace.

``plane_depth`` is the ground plane's NDC depth as an affine function of NDC
x, y; it is checked against projecting points of the plane, and the images
of both paths (the single pass forced by making ``plane_depth`` refuse) are
compared on a real scene."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.render import Camera
from morphplayer.render import ground as ground_mod
from morphplayer.render.ground import plane_depth
from tests.render.scenes import load_scene

from .scenes import asset, scene_image


def _camera(pitch=20.0, yaw=30.0, distance=4.0, target=(0.0, 0.9, 0.0)):
    return Camera(target=np.array(target), distance=distance, yaw_deg=yaw, pitch_deg=pitch)


@pytest.mark.parametrize("pitch,yaw,height", [(20.0, 30.0, 0.0), (60.0, -110.0, 0.3), (5.0, 200.0, -0.5)])
def test_plane_depth_is_the_projected_depth_of_the_plane(pitch, yaw, height):
    cam = _camera(pitch, yaw)
    vp = cam.view_projection(16 / 9)
    abc = plane_depth(vp, height, cam.eye)
    assert abc is not None
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(-20, 20, 500), np.full(500, height), rng.uniform(-20, 20, 500), np.ones(500)]
    clip = pts @ vp.T
    front = clip[:, 3] > 1e-6
    ndc = clip[front, :3] / clip[front, 3:]
    want = ndc[:, 2]
    got = abc[0] * ndc[:, 0] + abc[1] * ndc[:, 1] + abc[2]
    assert front.sum() > 100
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_plane_depth_refuses_where_the_split_would_differ():
    cam = _camera(pitch=-30.0)                       # eye below the ground: the single pass shows sky
    assert cam.eye[1] < 0.0
    assert plane_depth(cam.view_projection(1.5), 0.0, cam.eye) is None
    low = _camera(pitch=0.0, distance=4.0, target=(0.0, 0.01, 0.0))   # ground nearer than the near plane
    assert low.eye[1] < low.near * np.tan(np.radians(low.fov_y_deg / 2))   # at the foot of the screen
    assert plane_depth(low.view_projection(1.5), 0.0, low.eye) is None


def _both(renderer, snapshot, draw, monkeypatch):
    split = draw()
    with monkeypatch.context() as m:
        m.setattr(ground_mod, "plane_depth", lambda *a, **k: None)
        single = draw()
    return split, single


@pytest.mark.parametrize("pitch", [12.0, 45.0])
def test_split_passes_draw_the_single_pass_pixels(renderer, snapshot, monkeypatch, pitch):
    scene = load_scene(f"{asset('human.glb')}#Walk")
    cam = _camera(pitch=pitch, yaw=35.0, distance=3.5)
    assert plane_depth(cam.view_projection(16 / 9), 0.0, cam.eye) is not None   # the split path runs
    split, single = _both(renderer, snapshot,
                          lambda: scene_image(renderer, snapshot, scene, 1.0, camera=cam), monkeypatch)
    d = np.abs(split.astype(int) - single.astype(int)).max(axis=2)
    # Same shader arithmetic for sky and ground; only the depth differs in
    # rounding (rasterised plane against per-pixel formula), which can flip
    # a pixel where a foot meets the ground, and the far line's pixels
    # (both sides the horizon colour there).
    # (Measured: 6 of 57,600 pixels by 1/255 at pitch 12, none at 45.)
    assert (d > 0).mean() <= 1e-3 and d.max() <= 2, ((d > 0).sum(), d.max())

