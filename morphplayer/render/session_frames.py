"""Turn a player Session's frames into what the Renderer draws (the morph).

Duck-typed on the Session (``evaluate(t)``, ``meta.parents``, ``meta.top``,
``characters``, ``duration``) so render/ does not import the player layer;
the command line and the UI both call this, so a capture shows exactly what
the window shows.

The meta-mesh dissolve (DESIGN.md step 8): A's mesh is drawn with visibility
``1 - w``, B's with ``w`` and the complementary dither; the skinning matrices
already carry the Session's shrink of one-side parts.  The meta-skeleton is
added as a skeleton coloured from A's colour to B's with ``w`` (drawn when a
character has no mesh, or when the caller shows skeletons).
"""
from __future__ import annotations

import numpy as np

from .frame import CharacterDraw, Frame, SkeletonDraw

A_COLOR = (0.95, 0.62, 0.20, 1.0)   # character A (the UI's style uses the same)
B_COLOR = (0.35, 0.62, 0.98, 1.0)   # character B


def measure_session(session, samples: int = 9) -> tuple[float, float]:
    """``(ground height, scale)`` over the clip: the lowest skinned vertex or
    joint at ``samples`` times, and the largest figure size."""
    from ..core.skinning import skin_vertices
    low = np.inf
    sizes = [c.mesh.size() if c.mesh is not None else c.motion.skeleton.size() for c in session.characters]
    for t in np.linspace(0.0, session.duration, samples):
        f = session.evaluate(float(t))
        low = min(low, float(f.world_pos[:, 1].min()))
        for c, cf in zip(session.characters, f.characters):
            if c.mesh is not None and cf.weight > 0:
                low = min(low, float(skin_vertices(c.mesh, cf.skin)[:, 1].min()))
    return (float(low) if np.isfinite(low) else 0.0), float(max(sizes))


def session_frame(session, t: float, handles: dict | None = None, ground: float = 0.0,
                  scale: float | None = None, skeleton: bool | None = None) -> Frame:
    """The :class:`Frame` of ``session`` at timeline time ``t``.

    handles: ``{"a": handle, "b": handle}`` from ``Renderer.add_character``;
    without it the character keys stand in (``bind_handles`` swaps them).
    skeleton: draw the meta-skeleton (default: only when a side has no mesh).
    """
    f = session.evaluate(float(t))
    chars = []
    has_mesh = True
    for key, cf, c, complement in (("a", f.characters[0], session.characters[0], False),
                                   ("b", f.characters[1], session.characters[1], True)):
        if c.mesh is None:
            has_mesh = False
            continue
        h = key if handles is None else handles.get(key)
        if h is not None and cf.weight > 0.0:
            chars.append(CharacterDraw(h, cf.skin, visibility=float(cf.weight), complement=complement))
    skels = []
    if skeleton or (skeleton is None and not has_mesh):
        w = float(f.w)
        col = tuple((1 - w) * a + w * b for a, b in zip(A_COLOR, B_COLOR))
        skels.append(SkeletonDraw(f.world_pos, session.meta.parents, color=col))
    return Frame(chars, skels, ground_height=ground, scale=scale,
                 follow=f.world_pos[session.meta.top].copy(), time=float(t))


def session_frame_fn(session):
    """``times -> [Frame]`` for :func:`morphplayer.render.capture.render_scene`."""
    ground, scale = measure_session(session)
    return lambda times: [session_frame(session, t, None, ground, scale) for t in np.atleast_1d(times)]


def sheet_times(session, before: int = 2, inside: int = 8, after: int = 2) -> list:
    """Contact-sheet times that tell a morph's story: ``before`` frames ahead
    of the window, ``inside`` spread through it, ``after`` past it."""
    start, end = session.window
    d = session.duration
    return ([start * (k + 0.5) / before for k in range(before)]
            + list(np.linspace(start, end, inside))
            + [end + (d - end) * (k + 1) / after for k in range(after)])
