"""Mouse and keyboard camera control over :class:`morphplayer.render.Camera`.

No GL and no imgui here: the viewport panel turns imgui mouse deltas into
calls to :meth:`CameraControl.orbit`, :meth:`pan` and :meth:`zoom`, so the
arithmetic is testable on its own.

- left drag: orbit (yaw/pitch about the target; pitch clamped short of the poles);
- right or middle drag (or shift + left): pan in the view plane, at the speed
  that keeps the point under the cursor under the cursor at the target's depth;
- wheel: zoom (exponential in the number of wheel steps, never through the target);
- ``F``: frame all (the bounds given by the scene); ``follow``: the target
  tracks the character's root on the ground plane, keeping the offset the
  user panned to.
"""
from __future__ import annotations

import math

import numpy as np

from ..render.camera import Camera

ORBIT_DEG_PER_PX = 0.35
ZOOM_PER_STEP = 0.88     # distance factor per wheel step towards the target
PITCH_LIMIT = 85.0
MIN_DISTANCE = 1e-3


class CameraControl:
    """The viewer's camera and how input moves it.

    camera: the :class:`Camera` drawn with (replaced, not mutated, by framing).
    follow: whether :meth:`update_follow` moves the target with the root.
    """

    def __init__(self, camera: Camera | None = None, follow: bool = True):
        self.camera = camera or Camera(np.zeros(3), 4.0)
        self.follow = follow
        self._follow_offset = np.zeros(3)   # target - root (xz), set by panning
        self._last_root = None

    # ------------------------------------------------------------ mouse
    def orbit(self, dx_px: float, dy_px: float) -> None:
        """Drag right turns the view to the right (camera moves left)."""
        c = self.camera
        c.yaw_deg = (c.yaw_deg - dx_px * ORBIT_DEG_PER_PX + 180.0) % 360.0 - 180.0
        c.pitch_deg = float(np.clip(c.pitch_deg + dy_px * ORBIT_DEG_PER_PX, -PITCH_LIMIT, PITCH_LIMIT))

    def pan(self, dx_px: float, dy_px: float, viewport_h_px: float) -> None:
        """Move the target in the view plane so the scene follows the cursor."""
        c = self.camera
        per_px = 2.0 * c.distance * math.tan(math.radians(c.fov_y_deg) / 2) / max(viewport_h_px, 1.0)
        d = c.direction()
        right = np.cross((0.0, 1.0, 0.0), d)
        n = np.linalg.norm(right)
        right = right / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
        up = np.cross(d, right)
        delta = (-dx_px * right + dy_px * up) * per_px
        c.target = c.target + delta
        self._follow_offset = self._follow_offset + delta * np.array([1.0, 0.0, 1.0])

    def zoom(self, steps: float) -> None:
        """Positive steps (wheel up) move closer."""
        c = self.camera
        c.distance = max(MIN_DISTANCE, c.distance * ZOOM_PER_STEP ** float(steps))

    # ---------------------------------------------------------- framing
    def frame_all(self, lo, hi, aspect: float) -> None:
        """Look at the box ``lo..hi`` from the current direction, fitting it."""
        c = self.camera
        self.camera = Camera.framing(lo, hi, aspect, c.yaw_deg, c.pitch_deg, c.fov_y_deg)
        self._follow_offset = np.zeros(3)
        self._last_root = None

    def update_follow(self, root) -> None:
        """Track ``root (3,)`` on the ground plane if following."""
        if root is None:
            return
        root = np.asarray(root, np.float64)
        if self.follow:
            if self._last_root is None:
                # Keep the current view: remember where the target sits relative to the root.
                self._follow_offset = (self.camera.target - root) * np.array([1.0, 0.0, 1.0])
            t = self.camera.target.copy()
            t[0], t[2] = root[0] + self._follow_offset[0], root[2] + self._follow_offset[2]
            self.camera.target = t
            self._last_root = root
        else:
            self._last_root = None

    def set_follow(self, on: bool) -> None:
        self.follow = bool(on)
        self._last_root = None

    # ----------------------------------------------------- scene file
    def to_dict(self) -> dict:
        c = self.camera
        return {"target": [float(x) for x in c.target], "distance": float(c.distance),
                "yaw": float(c.yaw_deg), "pitch": float(c.pitch_deg), "fov": float(c.fov_y_deg),
                "follow": bool(self.follow)}

    def from_dict(self, d: dict) -> None:
        """Restore what :meth:`to_dict` wrote; missing keys keep their value."""
        c = self.camera
        if "target" in d:
            c.target = np.asarray(d["target"], np.float64).reshape(3)
        c.distance = float(d.get("distance", c.distance))
        c.yaw_deg = float(d.get("yaw", c.yaw_deg))
        c.pitch_deg = float(d.get("pitch", c.pitch_deg))
        c.fov_y_deg = float(d.get("fov", c.fov_y_deg))
        self.set_follow(d.get("follow", self.follow))
