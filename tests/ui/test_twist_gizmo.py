"""The twist handle: select a joint in the Alignment panel, drag the
ImGuizmo ring drawn at it in the 3D view, and the joint's twist follows
(one undo step per drag); plus the matrix -> twist conversion without GL."""
import math

import numpy as np
import pytest

from morphplayer.player import protocol
from morphplayer.ui.gizmo import from_gizmo, handle_matrix, to_gizmo, twist_degrees, wrap
from morphplayer.ui.testing import center

JOINT = "LeftLeg"


def _rotation(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k
    return m


@pytest.mark.parametrize("deg", [0.0, 12.5, -37.0, 120.0, -179.0])
def test_twist_degrees_is_the_angle_about_the_bone_axis(deg):
    axis = np.array([0.3, -0.9, 0.2])
    m = _rotation(axis, deg)
    assert twist_degrees(m, axis) == pytest.approx(deg, abs=1e-9)
    assert twist_degrees(m, -axis) == pytest.approx(-deg, abs=1e-9)
    # A swing about a perpendicular axis is no twist.
    perp = np.cross(axis, [1.0, 0.0, 0.0])
    assert twist_degrees(_rotation(perp, 25.0), axis) == pytest.approx(0.0, abs=1e-9)
    assert wrap(deg + 360.0) == pytest.approx(deg)


def test_gizmo_matrices_are_column_major_and_the_handle_turns_about_the_axis():
    m = handle_matrix(np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0]) @ _rotation([1, 1, 0], 30)[:3, :3].T)
    g = to_gizmo(m)
    assert list(g.values[12:15]) == pytest.approx([1.0, 2.0, 3.0])   # translation in the last column
    assert from_gizmo(g) == pytest.approx(m, abs=1e-6)
    assert m[:3, :3] @ m[:3, :3].T == pytest.approx(np.eye(3), abs=1e-12)


def _ring_drag(ui, d, joint=JOINT, degrees=40.0):
    """Select ``joint``, find its ring on screen and drag along it by ``degrees``
    (in the handle's own right-handed sense about the bone axis)."""
    app = ui.app
    app.show_timing = False
    app.bring_to_front.add("Alignment")
    d.frames(2)
    al = app.panels["alignment"]
    if al.selected != joint:
        d.click(*center(al.rects[f"joint:{joint}"]))
    assert al.selected == joint
    d.move(5, 5)          # off the panels: nothing hovered
    with_handle = ui.image()
    al.selected = None
    d.frames(1)
    without = ui.image()
    al.selected = joint
    d.frames(1)
    vp = app.panels["viewport"]
    x, y, w, h = vp.rect
    m = vp.twist_gizmo.last_matrix
    cam = app.camera.camera
    vpm = cam.view_projection(w / h)

    def proj(p):
        q = vpm @ np.append(p, 1.0)
        return x + (q[0] / q[3] + 1) / 2 * w, y + (1 - q[1] / q[3]) / 2 * h

    diff = np.abs(with_handle.astype(int) - without.astype(int)).sum(2) > 30
    inside = np.zeros_like(diff)
    inside[int(y) + 50:int(y + h), int(x):int(x + w)] = True     # the view, below its text overlay
    ring = diff & inside
    assert ring.sum() > 100, "the handle is drawn in the 3D view"
    pos, X, Y = m[:3, 3], m[:3, 0], m[:3, 1]
    ts = np.linspace(0, 2 * np.pi, 90, endpoint=False)

    def on_ring(t, r):
        return proj(pos + r * (math.cos(t) * X + math.sin(t) * Y))
    # The ring's radius in the world: the one whose projection lies on the drawn pixels.
    best = (-1.0, None)
    for r in np.linspace(0.01, 1.0, 200) * np.linalg.norm(cam.eye - pos):
        p = np.array([on_ring(t, r) for t in ts]).round().astype(int)
        ok = (p[:, 0] >= 0) & (p[:, 0] < ring.shape[1]) & (p[:, 1] >= 0) & (p[:, 1] < ring.shape[0])
        score = ring[p[ok, 1], p[ok, 0]].mean() if ok.any() else 0.0
        best = max(best, (score, r), key=lambda b: b[0])
    assert best[0] > 0.4, "the ring lies where the handle matrix says"
    r = best[1]
    # Start where the ring is widest on screen; end ``degrees`` further on.
    speed = [np.hypot(*np.subtract(on_ring(t + 0.05, r), on_ring(t, r))) for t in ts]
    t0 = ts[int(np.argmax(speed))]
    a, b = on_ring(t0, r), on_ring(t0 + math.radians(degrees), r)
    d.drag(*a, *b, steps=8)
    d.frames(1)


def test_dragging_the_ring_twists_the_joint_live_and_one_undo_restores_it(make_ui, demo_scene):
    ui, d = make_ui((960, 540))
    app = ui.app
    s = app.session
    assert protocol.twists(s).get(JOINT, 0.0) == 0.0
    skin0 = np.array(s.evaluate(s.time).characters[1].skin)
    yaw0 = app.camera.camera.yaw_deg
    n0 = len(app.history)
    _ring_drag(ui, d, degrees=40.0)
    tw = protocol.twists(s).get(JOINT, 0.0)
    assert 25.0 < tw < 55.0, tw             # the drag's way round the bone, about as far
    assert app.last_error is None
    assert app.camera.camera.yaw_deg == yaw0, "the camera stays put while the handle is dragged"
    skin1 = np.array(s.evaluate(s.time).characters[1].skin)
    assert np.abs(skin1 - skin0).max() > 1e-4, "B's retargeted pose follows the twist"
    assert len(app.history) == n0 + 1, "one drag, one undo step"
    app.undo()
    assert protocol.twists(s).get(JOINT, 0.0) == 0.0
    assert np.array(s.evaluate(s.time).characters[1].skin) == pytest.approx(skin0, abs=1e-9)

    # The other way round: a negative twist.
    _ring_drag(ui, d, degrees=-30.0)
    assert -45.0 < protocol.twists(s).get(JOINT, 0.0) < -15.0


def test_clicking_the_selected_joint_again_hides_the_handle(make_ui, demo_scene):
    ui, d = make_ui((960, 540))
    app = ui.app
    app.bring_to_front.add("Alignment")
    d.frames(2)
    al = app.panels["alignment"]
    d.click(*center(al.rects[f"joint:{JOINT}"]))
    assert al.selected == JOINT
    d.click(*center(al.rects[f"joint:{JOINT}"]))
    assert al.selected is None
