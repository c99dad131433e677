"""The one place the UI meets the player layer: load a scene into a session,
turn a session's frame into what the Renderer draws, save a scene.

Panels call the session's intent methods directly; what needs knowledge of
how the session and the renderer fit (handles, bounds, the transition
window on the timeline) lives here, so a change of either side is one edit.

Until the player's :class:`~morphplayer.player.session.Session` exists in a
checkout, :class:`PreviewSession` stands in: it plays each character's own
motion side by side through :func:`morphplayer.render.scene.frames_from_scene`
(no morph), with the same clock intents, so the viewer still works.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np


# ------------------------------------------------------------------ clock
class Clock:
    """Playback state: time, playing, speed, loop over ``[0, duration]``."""

    def __init__(self, duration: float, fps: float):
        self.duration = max(float(duration), 0.0)
        self.fps = float(fps)
        self.time = 0.0
        self.playing = False
        self.speed = 1.0
        self.loop = True

    def play(self):
        if not self.loop and self.time >= self.duration:
            self.time = 0.0
        self.playing = True

    def pause(self):
        self.playing = False

    def seek(self, t: float):
        self.time = float(min(max(t, 0.0), self.duration))

    def step(self, frames: int = 1):
        self.playing = False
        k = round(self.time * self.fps) + int(frames)
        self.seek(k / self.fps)

    def set_speed(self, speed: float):
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, not {speed!r}")
        self.speed = float(speed)

    def set_loop(self, loop: bool):
        self.loop = bool(loop)

    def advance(self, dt: float):
        if not self.playing:
            return
        t = self.time + dt * self.speed
        if t > self.duration:
            if self.loop and self.duration > 0:
                t = t % self.duration
            else:
                t, self.playing = self.duration, False
        self.time = t


class PreviewSession(Clock):
    """Stand-in session over :mod:`morphplayer.render.scene` (see module doc)."""

    preview = True

    def __init__(self, scene):
        super().__init__(scene.duration, scene.fps)
        self.scene = scene
        self.path = scene.path
        self.mapping = None
        if scene.map is not None and len(scene.characters) == 2:
            from ..io.mapfile import read_mapfile
            self.set_map(read_mapfile(scene.map))

    def set_map(self, mapping):
        from ..core.correspondence import bind_mapping
        a, b = (c.motion.skeleton for c in self.scene.characters)
        bind_mapping(mapping, a, b)          # refuses a bad map before anything changes
        self.mapping = mapping

    def set_twist(self, joint: str, degrees: float):
        from ..core.correspondence import Mapping
        m = self.mapping
        tw = dict(m.twist)
        if degrees == 0.0:
            tw.pop(joint, None)
        else:
            tw[joint] = float(degrees)
        self.set_map(Mapping(m.pairs, tw, m.source, m.target, m.confidence))

    def evaluate(self, t: float):
        from ..render.scene import frames_from_scene
        return frames_from_scene(self.scene, [t])[0]


# ------------------------------------------------------------------ loading
def load_session(path):
    """A session for the scene file (or motion file) at ``path``; InputError on bad input."""
    from ..render.scene import load_scene
    return PreviewSession(load_scene(path))


def meshes(session) -> dict:
    """``{character key: SkinnedMesh}`` the renderer must upload."""
    if isinstance(session, PreviewSession):
        return {c.key: c.mesh for c in session.scene.characters if c.mesh is not None}
    return {}


def render_frame(session, handles: dict):
    """The Renderer's :class:`Frame` at the session's current time."""
    f = session.evaluate(session.time)
    return replace(f, characters=[replace(c, handle=handles[c.handle]) for c in f.characters
                                  if c.handle in handles])


def bounds(session, samples: int = 9):
    """``(lo, hi)`` world box of what is drawn over the clip (for frame-all),
    ``None`` if nothing is drawn."""
    from ..core.skinning import skin_vertices
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    meshes_ = meshes(session)
    for t in np.linspace(0.0, session.duration, samples):
        f = session.evaluate(t)
        for c in f.characters:
            m = meshes_.get(c.handle)
            if m is None:
                continue
            p = skin_vertices(m, np.asarray(c.skin))
            lo, hi = np.minimum(lo, p.reshape(-1, 3).min(0)), np.maximum(hi, p.reshape(-1, 3).max(0))
        for s in f.skeletons:
            p = np.asarray(s.positions).reshape(-1, 3)
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    if not np.all(np.isfinite(lo)):
        return None
    return lo, hi


def skeletons(session):
    """``(A's skeleton, B's skeleton or None)``."""
    if isinstance(session, PreviewSession):
        cs = session.scene.characters
        return cs[0].motion.skeleton, (cs[1].motion.skeleton if len(cs) > 1 else None)
    return None, None


def character_names(session) -> tuple:
    """Display names of A and B (their motion files)."""
    if isinstance(session, PreviewSession):
        cs = session.scene.characters
        return tuple(c.motion.name or c.key for c in cs) + ("",) * (2 - len(cs))
    return ("A", "B")


def mapping(session):
    """The session's current (valid) :class:`Mapping`, or None."""
    return getattr(session, "mapping", None)


def apply_mapping(session, m) -> None:
    """Make ``m`` the session's map (MappingError if refused; nothing changes then)."""
    session.set_map(m)


def twists(session) -> dict:
    m = mapping(session)
    return dict(m.twist) if m is not None else {}


def set_twist(session, joint: str, degrees: float) -> None:
    session.set_twist(joint, float(degrees))


def camera_settings(session) -> dict | None:
    if isinstance(session, PreviewSession):
        return dict(session.scene.camera or {})
    return None


def overlay_lines(session) -> list:
    lines = [f"t = {session.time:.2f} s"]
    w = weight_at(session, session.time)
    if w is not None:
        lines.append(f"morph w = {w:.2f}")
    if getattr(session, "preview", False):
        lines.append("preview: each character plays its own motion")
    return lines


def frame_rate(session) -> float:
    return float(getattr(session, "fps", 30.0))


def weight_at(session, t):
    return None


def transition_window(session):
    """``(start, end)`` seconds of the morph window on the timeline, or None."""
    return None


def weight_curve(session, n: int):
    """``[(u, w(u))]`` over the window, for drawing, or None."""
    return None


def save_scene(app, path):
    raise NotImplementedError("saving scenes needs the player's Session")
