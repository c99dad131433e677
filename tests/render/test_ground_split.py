"""Sky and ground as two clipped passes (render/ground.py, issue 16) give the
pixels of the single full-screen pass they replace; the ground as a mesh
with the fog per vertex gives them within the fog's interpolation error,
and the sky clipped to its own pixels gives the full-screen sky's.

``plane_depth`` is the ground plane's NDC depth as an affine function of NDC
x, y; it is checked against projecting points of the plane, and the images
of both paths (the single pass forced by making ``plane_depth`` refuse) are
compared on a real scene."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.render import Camera
from morphplayer.render import ground as ground_mod
from morphplayer.render.ground import FOG_STEPS, MESH_SEGMENTS, ground_mesh, plane_depth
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
    renderer.ground.use_mesh = False    # the plane triangle: the exact reference of the split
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



def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def test_ground_mesh_fog_is_within_its_bound_of_the_exact_fog():
    """The fog per vertex, interpolated over each triangle of the mesh (what
    perspective-correct interpolation does on the plane: linear in world
    x, z), against smoothstep of the exact distance, on every triangle."""
    vert, tris = ground_mesh(FOG_STEPS, MESH_SEGMENTS)
    f0, f1, outer = 4.5, 9.5, 400.0                  # extent 10; the shader's radii
    k = vert[:, 0].astype(np.float64)
    r = np.where(k < 0.5, 0.0, np.where(k > FOG_STEPS + 1.5, outer, f0 + (f1 - f0) * (k - 1) / FOG_STEPS))
    xz = r[:, None] * vert[:, 1:].astype(np.float64)
    fog = _smoothstep(f0, f1, r)
    inner = tris[:len(tris) - 2 * MESH_SEGMENTS]
    band = tris[len(tris) - 2 * MESH_SEGMENTS:]
    assert np.all(fog[band] == 1.0)                  # beyond the fog's end: one colour, exact
    g = np.linspace(0, 1, 21)
    u, v = np.meshgrid(g, g)
    keep = u + v <= 1
    bary = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], 1)       # (S, 3)
    pts = np.einsum("sk,tkc->tsc", bary, xz[inner])                      # (T, S, 2)
    got = np.einsum("sk,tk->ts", bary, fog[inner])
    want = _smoothstep(f0, f1, np.linalg.norm(pts, axis=-1))
    err = np.abs(got - want).max()
    # Bound: piecewise linear smoothstep, 6 / (8 K^2), plus the chords'
    # sagitta, 1.5 / (f1 - f0) * f1 * (1 - cos(pi / N)).
    bound = 6 / (8 * FOG_STEPS ** 2) + 1.5 * f1 / (f1 - f0) * (1 - np.cos(np.pi / MESH_SEGMENTS))
    assert 0.3 * bound < err <= bound, (err, bound)
    # The default colours: ground and horizon differ by at most 0.14, so
    # the fog's error moves a pixel by under 1/255.
    assert err * 0.14 < 1 / 255


@pytest.mark.parametrize("pitch", [12.0, 45.0])
def test_ground_mesh_draws_the_single_pass_pixels(renderer, snapshot, monkeypatch, pitch):
    scene = load_scene(f"{asset('human.glb')}#Walk")
    cam = _camera(pitch=pitch, yaw=35.0, distance=3.5)
    assert renderer.ground.use_mesh
    mesh, single = _both(renderer, snapshot,
                         lambda: scene_image(renderer, snapshot, scene, 1.0, camera=cam), monkeypatch)
    d = np.abs(mesh.astype(int) - single.astype(int)).max(axis=2)
    # The fog per vertex is within 1/255 of the exact one (the test above);
    # the depth can flip a pixel where a foot meets the ground as for the
    # plane triangle.  (Measured at 643x560: 2-8% of the pixels by 1/255,
    # none by more.)
    assert (d > 1).mean() <= 1e-3 and d.max() <= 2, ((d > 1).sum(), d.max())
    assert (d > 0).mean() > 0    # the mesh path ran (its fog is not bit-exact)


@pytest.mark.parametrize("pitch", [3.0, 25.0, 80.0])
def test_clipped_sky_draws_the_full_screen_sky_pixels(renderer, snapshot, pitch):
    """The sky drawn only where the plane lies beyond the far plane or
    behind the eye, against the sky over every pixel with the depth test
    leaving the ground's: the same image."""
    scene = load_scene(f"{asset('human.glb')}#Walk")
    cam = _camera(pitch=pitch, yaw=35.0, distance=6.0)
    assert plane_depth(cam.view_projection(16 / 9), 0.0, cam.eye) is not None
    clipped = scene_image(renderer, snapshot, scene, 1.0, camera=cam)
    renderer.ground.clip_sky = False
    full = scene_image(renderer, snapshot, scene, 1.0, camera=cam)
    assert np.array_equal(clipped, full)


def _depth(renderer, cam, size=(320, 180)):
    from morphplayer.render import Frame
    ctx = renderer.ctx
    tex, dt = ctx.texture(size, 4), ctx.depth_texture(size)
    fbo = ctx.framebuffer([tex], dt)
    try:
        renderer.draw(Frame([]), cam, fbo)
        return np.frombuffer(dt.read(), "f4").reshape(size[1], size[0]).copy()
    finally:
        fbo.release(), dt.release(), tex.release()


@pytest.mark.parametrize("pitch", [3.0, 8.0, 14.0])
def test_mesh_and_clipped_sky_leave_the_reference_depth(renderer, pitch):
    """The depth the figures are tested against: the clipped sky writes none
    (the cleared 1 stays, as under the full-screen sky: bit-equal), and the
    ground mesh covers exactly the plane triangle's pixels with its depth
    (to float rounding: the same plane rasterised from other vertices)."""
    cam = _camera(pitch=pitch, yaw=35.0, distance=6.0)
    assert plane_depth(cam.view_projection(16 / 9), 0.0, cam.eye) is not None
    renderer.ground.sky_cache = False     # the passes themselves (the cache: test_sky_cache.py)
    new = _depth(renderer, cam)
    renderer.ground.clip_sky = False
    full_sky = _depth(renderer, cam)
    renderer.ground.use_mesh = False
    plane = _depth(renderer, cam)
    assert (new == 1.0).mean() > 0.05 and (new < 1.0).mean() > 0.3   # both sky and ground on screen
    assert np.array_equal(new, full_sky)
    assert np.array_equal(full_sky == 1.0, plane == 1.0)               # no crack, no ground past the far line
    assert np.abs(full_sky - plane).max() <= 1e-6                     # measured 1.8e-7
