"""Camera maths (numpy only)."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.render.camera import Camera, FollowCamera, look_at, perspective


def _ndc(cam, pts, aspect):
    h = np.c_[pts, np.ones(len(pts))] @ cam.view_projection(aspect).T
    return h[:, :3] / h[:, 3:]


@pytest.mark.parametrize("yaw,pitch,aspect", [(35, 15, 16 / 9), (0, 0, 1.0), (-120, 40, 0.5), (90, 5, 2.4)])
def test_framing_fits_the_box_tightly(yaw, pitch, aspect):
    lo, hi = np.array([-0.3, 0.0, -1.0]), np.array([0.4, 0.8, 1.3])   # a long, low dog
    cam = Camera.framing(lo, hi, aspect, yaw, pitch, margin=1.1)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    ndc = _ndc(cam, corners, aspect)
    extent = np.abs(ndc[:, :2]).max()
    assert extent <= 1 / 1.1 + 1e-9          # all inside, with the margin
    assert extent >= 1 / 1.1 - 1e-6          # and no farther than needed
    assert np.all(np.abs(ndc[:, 2]) < 1)     # between the clip planes


def test_look_at_and_perspective():
    v = look_at((1.0, 2.0, 3.0), (0.0, 0.0, 0.0))
    r = v[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(v @ [1, 2, 3, 1], [0, 0, 0, 1], atol=1e-12)
    p = perspective(40, 1.5, 0.1, 100.0)
    for z, want in ((-0.1, -1.0), (-100.0, 1.0)):
        h = p @ [0, 0, z, 1]
        assert h[2] / h[3] == pytest.approx(want)


def test_follow_camera_keeps_its_offset_on_the_ground_plane():
    base = Camera(np.array([0.1, 0.5, 0.2]), 3.0)
    rig = FollowCamera(base)
    cam = rig.at(np.array([5.0, 0.9, -2.0]))
    np.testing.assert_allclose(cam.target, [5.1, 0.5, -1.8])
    np.testing.assert_allclose(cam.eye - cam.target, base.eye - base.target)
    assert FollowCamera(base, axes="").at(np.array([5.0, 0, 0])) is base
