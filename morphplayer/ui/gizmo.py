"""The twist handle: an ImGuizmo rotation ring in the 3D view at the joint
selected in the Alignment panel, turning only about the joint's bone axis.

ImGuizmo's matrices are column-major float arrays (OpenGL style); ours are
row-major numpy acting on column vectors, so each one is transposed on the
way in.  The handle's matrix has its local Z along the bone axis and is
manipulated with ``ROTATE_Z`` in ``LOCAL`` mode: the only ring is the twist.
Each frame of a drag, ImGuizmo's delta matrix (this frame's rotation) is
turned into degrees about the bone axis (:func:`twist_degrees`) and added to
the twist the drag started from; the Alignment panel sets it through the
same undoable path as its slider (one undo step per drag).
"""
from __future__ import annotations

import math

import numpy as np
from imgui_bundle import imgui, imguizmo

from ..player import protocol

gizmo = imguizmo.im_guizmo


def to_gizmo(m) -> "gizmo.Matrix16":
    """Row-major ``(4, 4)`` (column vectors) -> ImGuizmo's column-major Matrix16."""
    return gizmo.Matrix16(np.asarray(m, np.float64).T.reshape(16).tolist())


def from_gizmo(m16) -> np.ndarray:
    """ImGuizmo's column-major Matrix16 -> row-major ``(4, 4)``."""
    return np.asarray(m16.values, np.float64).reshape(4, 4).T.copy()


def twist_degrees(delta, axis) -> float:
    """The rotation part of ``delta (4, 4)`` (row-major) as a twist about unit
    ``axis (3,)``: degrees, right-handed, in ``(-180, 180]`` (swing-twist)."""
    r = np.asarray(delta, np.float64)[:3, :3]
    # Orthonormalise (the gizmo's float matrix drifts), then the quaternion's
    # vector part projected on the axis gives the twist.
    u, _, vt = np.linalg.svd(r)
    r = u @ vt
    # q = (w, v): 4 w v = (r21 - r12, r02 - r20, r10 - r01) and 4 w^2 = 1 + trace;
    # the twist is 2 atan2(v . axis, w), both scaled by 4 w >= 0.
    d = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    a = np.asarray(axis, np.float64)
    a = a / max(np.linalg.norm(a), 1e-12)
    c = 1.0 + float(np.trace(r))
    if c < 1e-9 and abs(float(d @ a)) < 1e-9:   # a half turn
        return 180.0
    deg = math.degrees(2.0 * math.atan2(float(d @ a), c))
    return wrap(deg)


def wrap(deg: float) -> float:
    """Degrees into ``(-180, 180]``."""
    d = math.fmod(float(deg) + 180.0, 360.0)
    d = d + 360.0 if d <= 0.0 else d
    return d - 180.0


def joint_frame(session, joint: str):
    """``(position (3,), bone axis (3,))`` of the map's target joint ``joint``
    in the world, now; None where there is none (a preview, no bone)."""
    if session is None or not protocol.is_morph(session):
        return None
    _, tgt = protocol.skeletons(session)
    if tgt is None or joint not in tgt.names:
        return None
    j = tgt.names.index(joint)
    meta = session.meta
    node = (meta.node_b if session.map_sides[1] == "b" else meta.node_a)[j]
    axis = np.asarray(session.alignment.bone_axis[j], np.float64)
    if node < 0 or not np.any(axis):
        return None
    from ..core.quat import quat_to_mat3
    f = session.evaluate(session.time)
    world = f.world[node]
    # The aligned rest axis carried to the current pose.
    a = world[:3, :3] @ quat_to_mat3(meta.rest_world_rot[node]).T @ axis
    return world[:3, 3].copy(), a / np.linalg.norm(a)


def handle_matrix(pos, axis) -> np.ndarray:
    """Row-major ``(4, 4)``: at ``pos``, local Z along ``axis``."""
    z = np.asarray(axis, np.float64)
    ref = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, pos
    return m


class TwistGizmo:
    """State of the handle across frames (one drag at a time)."""

    def __init__(self, app):
        self.app = app
        self.drag_joint: str | None = None
        self.drag_total = 0.0       # degrees turned since the drag began
        self.drag_start = 0.0       # the twist when it began
        self.last_matrix = None     # the handle's row-major matrix, last frame (tests)

    def draw(self, rect, aspect: float) -> bool:
        """Draw the handle over the 3D view (inside its window, after its image)
        at the selected joint; apply a drag.  Returns whether the gizmo owns
        the mouse this frame (the camera must not move then)."""
        app = self.app
        panel = app.panels.get("alignment")
        joint = getattr(panel, "selected", None)
        s = app.session
        if joint is None or s is None:
            self._end()
            return False
        ok, jf = app.guarded("twist handle", joint_frame, s, joint)
        if not ok or jf is None:
            self._end()
            return False
        pos, axis = jf
        cam = app.camera.camera
        m = handle_matrix(pos, axis)
        self.last_matrix = m
        x, y, w, h = rect
        # begin_frame resets ImGuizmo's per-frame hover state (without it a ring
        # hovered once is never hovered again); it opens an empty, input-less
        # window of its own, whose draw list set_drawlist then swaps for ours.
        gizmo.begin_frame()
        gizmo.set_drawlist()
        gizmo.set_rect(x, y, w, h)
        gizmo.set_orthographic(False)
        obj, delta = to_gizmo(m), gizmo.Matrix16()
        gizmo.push_id(joint)
        changed = gizmo.manipulate(to_gizmo(cam.view()), to_gizmo(cam.projection(aspect)),
                                   gizmo.OPERATION.rotate_z, gizmo.MODE.local, obj, delta)
        using = gizmo.is_using()
        # is_over() stays False here (it wants ImGuizmo's own frame window);
        # the hovered handle is what tells the mouse is on the ring.
        over = gizmo.is_over() or gizmo.get_hovered_move_type() != gizmo.MOVETYPE.mt_none
        gizmo.pop_id()
        if using:
            if self.drag_joint != joint:
                self._end()
                self.drag_joint = joint
                self.drag_start = float(protocol.twists(s).get(joint, 0.0))
                self.drag_total = 0.0
                panel._drag_start[joint] = self.drag_start
            if changed:
                d = twist_degrees(from_gizmo(delta), axis)
                if d:
                    self.drag_total += d
                    panel.set_twist(joint, round(wrap(self.drag_start + self.drag_total), 6), merge=True)
        else:
            self._end()
        # Hovering the ring during a camera drag must not take the mouse from it.
        return bool(using or (over and not imgui.is_any_item_active()))

    def _end(self) -> None:
        if self.drag_joint is not None:
            panel = self.app.panels.get("alignment")
            if panel is not None:
                panel._drag_start.pop(self.drag_joint, None)
            self.app.history.seal()
            self.drag_joint = None
