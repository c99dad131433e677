"""Camera control arithmetic and the undo stack, without GL."""
import numpy as np
import pytest

from morphplayer.render.camera import Camera
from morphplayer.ui.camera_control import PITCH_LIMIT, CameraControl
from morphplayer.ui.history import History


def _project(cam, p, aspect=16 / 9):
    q = cam.view_projection(aspect) @ np.append(p, 1.0)
    return q[:2] / q[3]


def test_orbit_keeps_the_target_and_distance_and_clamps_pitch():
    c = CameraControl(Camera(np.array([1.0, 1.0, 0.0]), 5.0, 0.0, 10.0))
    c.orbit(100, 0)
    assert c.camera.yaw_deg == pytest.approx(-35.0)
    assert np.linalg.norm(c.camera.eye - c.camera.target) == pytest.approx(5.0)
    c.orbit(0, 10000)
    assert c.camera.pitch_deg == PITCH_LIMIT


def test_pan_moves_the_scene_with_the_cursor():
    c = CameraControl(Camera(np.zeros(3), 4.0, 30.0, 20.0))
    h = 400.0
    p = np.array([0.0, 0.0, 0.0])
    before = _project(c.camera, p)
    c.pan(40, 0, h)                     # drag 40 px right: the target point moves right on screen
    after = _project(c.camera, p)
    # NDC x spans 2 over the viewport width (h * aspect): the point follows the cursor exactly.
    assert after[0] - before[0] == pytest.approx(2 * 40 / (h * 16 / 9), rel=1e-6)
    assert after[1] == pytest.approx(before[1], abs=1e-9)


def test_zoom_is_exponential_and_never_passes_the_target():
    c = CameraControl(Camera(np.zeros(3), 10.0))
    c.zoom(1)
    d1 = c.camera.distance
    c.zoom(-1)
    assert c.camera.distance == pytest.approx(10.0)
    c.zoom(1000)
    assert 0 < c.camera.distance < d1


def test_frame_all_fits_the_box_and_follow_tracks_the_root_on_the_ground():
    c = CameraControl(Camera(np.zeros(3), 1.0))
    lo, hi = np.array([-1.0, 0.0, -0.5]), np.array([1.0, 2.0, 0.5])
    c.frame_all(lo, hi, 16 / 9)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    ndc = np.array([_project(c.camera, p) for p in corners])
    assert np.abs(ndc).max() <= 1.0 and np.abs(ndc).max() > 0.8
    c.set_follow(True)
    t0 = c.camera.target.copy()
    c.update_follow(np.array([0.0, 1.0, 0.0]))
    c.update_follow(np.array([3.0, 1.5, -2.0]))
    assert c.camera.target == pytest.approx(t0 + np.array([3.0, 0.0, -2.0]))


def test_camera_round_trips_through_a_dict():
    c = CameraControl(Camera(np.array([1.0, 2.0, 3.0]), 7.0, 12.0, -5.0, 40.0), follow=False)
    d = CameraControl()
    d.from_dict(c.to_dict())
    assert d.camera.distance == 7.0 and d.camera.yaw_deg == 12.0 and not d.follow
    assert d.camera.target == pytest.approx([1.0, 2.0, 3.0])


def test_history_undo_redo_merge_and_branch():
    state = {"v": 0}
    h = History()

    def setter(v):
        return lambda: state.__setitem__("v", v)
    state["v"] = 1
    h.push("one", setter(1), setter(0))
    for v in (2, 3, 4):           # a slider drag: one entry
        state["v"] = v
        h.push(f"drag {v}", setter(v), setter(1), merge_key="k")
    h.seal()
    assert len(h) == 2
    h.undo()
    assert state["v"] == 1
    h.redo()
    assert state["v"] == 4
    h.undo()
    h.undo()
    assert state["v"] == 0 and not h.can_undo
    h.redo()
    state["v"] = 9
    h.push("nine", setter(9), setter(1))       # a new edit drops the redo branch
    assert not h.can_redo and h.undo_label == "nine"


def test_a_failing_undo_keeps_the_entry():
    h = History()

    def boom():
        raise ValueError("no")
    h.push("x", lambda: None, boom)
    with pytest.raises(ValueError):
        h.undo()
    assert h.can_undo and h.undo_label == "x"
