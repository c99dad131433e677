"""Contact sheets for a batch: only the frames the sheet shows are drawn.

``morphplayer render`` draws every frame of a clip (it writes them all);
a review sheet needs ``count`` of them, so :func:`render_sheet` evaluates and
draws just those times, on the worker's own GL context, with the same
renderer, camera and sheet layout as ``render``.
"""
from __future__ import annotations

import numpy as np

from ..render.capture import capture, chunked
from ..render.encode import ContactSheet, EncoderThread
from ..render.renderer import Renderer
from ..io.clip_scene import Scene, SceneCharacter
from ..player.clip_session import ClipSession
from ..render.scene import bind_handles, clip_frames, place_characters, scene_camera
from ..render.target import RenderTarget

__all__ = ["render_sheet", "motion_scene"]


def motion_scene(path, motion, mesh=None) -> Scene:
    """A one-character :class:`Scene` of ``motion`` (Y up, metres), skinning
    ``mesh`` (same frame, joints bound by name) where given, else drawing
    the skeleton.  ``path`` names it in messages."""
    jm = None
    if mesh is not None:
        index = motion.skeleton.index
        if all(n in index for n in mesh.skeleton.names):
            jm = np.array([index[n] for n in mesh.skeleton.names], np.int64)
        else:
            mesh = None   # a mesh on other joints than the motion's: draw the skeleton
    scene = Scene(path, [SceneCharacter("a", motion, mesh, jm)])
    place_characters(scene)
    return scene


def render_sheet(ctx, scene: Scene, path, size=(320, 180), count: int = 12, aa: str = "auto",
                 samples: int = 4) -> int:
    """Write ``path`` (PNG, atomically): ``count`` evenly spaced times of
    ``scene`` over its duration, 4 to a row.  Returns the frames drawn."""
    times = np.linspace(0.0, scene.duration, max(1, count)) if scene.duration > 0 else np.zeros(1)
    renderer = Renderer(ctx)
    target = RenderTarget(ctx, size, samples, aa)
    encoder = None
    try:
        handles = {c.key: renderer.add_character(c.mesh) for c in scene.characters if c.mesh is not None}
        session = ClipSession(scene, place_characters)
        fn = lambda t: [bind_handles(f, handles) for f in clip_frames(session, t)]
        rig = scene_camera(session, target.aspect)
        n = len(times)
        sheet = ContactSheet(path, n, count=n, indices=range(n))
        encoder = EncoderThread([sheet], size)
        stats = capture(renderer, chunked(fn, times), lambda f: rig.at(f.follow), target, encoder, n)
        encoder.close()
        encoder = None
        return stats.frames
    finally:
        if encoder is not None:
            encoder.abort()
        target.release()
        renderer.release()
