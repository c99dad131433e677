"""An orbit camera: frames given bounds, follows a point (the character root).

Numpy only (no GL).  Matrices are row-major ``(4, 4)`` acting on column
vectors, like the rest of the project; the renderer transposes them once when
it sets the uniforms.  Y is up; yaw 0 looks along -Z (the camera sits on +Z),
positive yaw moves the camera towards +X, positive pitch looks down.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """World -> camera (view) matrix ``(4, 4)``; the camera looks along its -Z."""
    eye = np.asarray(eye, np.float64)
    f = np.asarray(target, np.float64) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight up/down: any side vector
        s = np.cross(f, (0.0, 0.0, 1.0))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL clip-space projection ``(4, 4)`` (depth -1..1)."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass
class Camera:
    """Orbit camera around ``target``.

    target: ``(3,)`` point looked at; yaw_deg / pitch_deg: direction from which
    it is seen; distance: eye to target; fov_y_deg: vertical field of view.
    Clip planes follow the distance so depth precision suits any scene unit
    (metres, centimetres).
    """
    target: np.ndarray
    distance: float
    yaw_deg: float = 35.0
    pitch_deg: float = 15.0
    fov_y_deg: float = 35.0

    def __post_init__(self):
        self.target = np.asarray(self.target, np.float64).reshape(3)

    # ----------------------------------------------------------- geometry
    def direction(self) -> np.ndarray:
        """Unit vector from the target to the eye."""
        y, p = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        return np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])

    @property
    def eye(self) -> np.ndarray:
        return self.target + self.distance * self.direction()

    @property
    def near(self) -> float:
        return self.distance * 0.02

    @property
    def far(self) -> float:
        return self.distance * 50.0

    def view(self) -> np.ndarray:
        return look_at(self.eye, self.target)

    def projection(self, aspect: float) -> np.ndarray:
        return perspective(self.fov_y_deg, aspect, self.near, self.far)

    def view_projection(self, aspect: float) -> np.ndarray:
        return self.projection(aspect) @ self.view()

    def sky_view_projection(self, aspect: float) -> np.ndarray:
        """:meth:`view_projection` seen from the origin (the view's rotation
        and the projection, no translation), computed from yaw, pitch and
        distance alone, so that it is the same array, bit for bit, wherever
        the target is (the sky drawn with it is kept between frames while
        the camera follows a figure, render/ground.py)."""
        m = look_at(self.distance * self.direction(), np.zeros(3))
        m[:3, 3] = 0.0
        return self.projection(aspect) @ m

    # ----------------------------------------------------------- framing
    @classmethod
    def framing(cls, lo, hi, aspect: float, yaw_deg: float = 35.0, pitch_deg: float = 15.0,
                fov_y_deg: float = 35.0, margin: float = 1.1) -> "Camera":
        """Camera looking at the centre of box ``lo..hi (3,)`` from the given
        direction, just far enough that all 8 corners are inside the view
        (times ``margin``).  Exact for the box, tighter than a bounding sphere,
        which matters for a long, low dog."""
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        cam = cls(0.5 * (lo + hi), 1.0, yaw_deg, pitch_deg, fov_y_deg)
        cam.distance = cam.fit_distance(lo, hi, aspect, margin)
        return cam

    def fit_distance(self, lo, hi, aspect: float, margin: float = 1.1) -> float:
        """Smallest distance at which box ``lo..hi`` fits the view from this
        direction, looking at ``self.target``."""
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])]) - self.target
        rot = look_at(self.direction(), np.zeros(3))[:3, :3]  # camera axes only
        c = corners @ rot.T              # camera space; the camera looks along -z
        tv = math.tan(math.radians(self.fov_y_deg) / 2)
        th = tv * aspect
        # A corner at camera-space (x, y, z) is inside when |x| <= th (d - z) etc.
        d = np.max(c[:, 2] + np.maximum(np.abs(c[:, 0]) * margin / th, np.abs(c[:, 1]) * margin / tv))
        return float(max(d, 1e-6))

    def follow(self, point, axes: str = "xz") -> "Camera":
        """A copy whose target is moved to ``point`` on the given axes
        (default: the ground plane, so the camera does not bob with the hips)."""
        t = self.target.copy()
        p = np.asarray(point, np.float64)
        for k, ax in enumerate("xyz"):
            if ax in axes:
                t[k] = p[k]
        return replace(self, target=t)


@dataclass
class FollowCamera:
    """A camera that keeps its offset from a followed point (the root).

    ``camera.target`` is relative to the point on the ``axes`` (default the
    ground plane, so the view does not bob with the hips); :meth:`at` gives
    the camera for one frame.  A fixed camera is ``FollowCamera(cam, axes="")``.
    """
    camera: Camera
    axes: str = "xz"

    def at(self, point) -> Camera:
        if not self.axes or point is None:
            return self.camera
        t = self.camera.target.copy()
        p = np.asarray(point, np.float64)
        for k, ax in enumerate("xyz"):
            if ax in self.axes:
                t[k] += p[k]
        return replace(self.camera, target=t)
