"""Turn a player Session's frames into what the Renderer draws (the morph).

Duck-typed on the Session (``evaluate(t)``, ``meta.parents``, ``meta.top``,
``characters``, ``duration``) so render/ does not import the player layer;
the command line and the UI both call this, so a capture shows exactly what
the window shows.

The meta-mesh dissolve (DESIGN.md step 8): A's mesh is drawn with visibility
``1 - w``, B's with ``w`` and the complementary dither; the skinning matrices
already carry the Session's shrink of one-side parts.  The meta-skeleton is
added as a skeleton coloured from A's colour to B's with ``w`` (drawn while a
character with no mesh is visible, or when the caller shows skeletons).

The surface morph (``morph="surface"``, the default where both characters
have meshes, :func:`morph_kind`): one meta-mesh
(:mod:`morphplayer.core.meta_mesh`) under the key :data:`META_KEY`, drawn
with A's skinning matrices then B's and the weight ``w``.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .frame import A_COLOR, B_COLOR, CharacterDraw, Frame, SkeletonDraw
META_KEY = "ab"                      # the surface meta-mesh's key in a Frame's handles


def morph_kind(session, choice: str | None = None) -> str:
    """``"surface"`` or ``"dissolve"``: ``choice`` where given, else surface
    when both characters have meshes.  ValueError for surface without two meshes."""
    from ..core.surface_morph import MORPH_KINDS
    both = all(c.mesh is not None for c in session.characters)
    if choice is None:
        return "surface" if both else "dissolve"
    if choice not in MORPH_KINDS:
        raise ValueError(f"morph must be 'surface' or 'dissolve', not {choice!r}")
    if choice == "surface" and not both:
        raise ValueError("the surface morph needs a mesh on both characters")
    return choice


def session_meta_mesh(session, use_cache: bool = True):
    """The :class:`~morphplayer.core.surface_morph.SurfaceMorph` of a Session's
    two meshes on its rig (correspondence cached on disk)."""
    from ..core.surface_morph import surface_morph
    return surface_morph(session.rig, [c.mesh for c in session.characters],
                         [c.skin_binding() for c in session.characters], use_cache=use_cache)


def measure_session(session, samples: int = 9) -> tuple[float, float]:
    """``(ground height, scale)`` over the clip: the lowest skinned vertex or
    joint at ``samples`` times -- or, where a character has no mesh (so the
    meta-skeleton is the figure drawn), the lowest vertex of that drawing, End
    Site bones included, so its feet touch the ground -- and the largest
    figure size.

    The ground is measured where each figure is itself (``w`` 0 or 1: both
    stand on one floor, :meth:`.core.morph.MorphRig.realign`), the window's
    two ends among the samples; a morph between figures of very different
    sizes can push a part below the floor for a moment (a 5 m knight's head
    grown on a dog's neck), which must not lift the whole clip off its floor.
    Only a timeline that is all window takes its morph frames."""
    from ..core.skinning import skin_vertices
    from .skeleton_draw import lowest_point
    lows = {True: np.inf, False: np.inf}  # own (w 0 or 1) / inside the window
    sizes = [c.mesh.size() if c.mesh is not None else c.motion.skeleton.size() for c in session.characters]
    start, end = session.window
    times = np.unique(np.concatenate([np.linspace(0.0, session.duration, samples),
                                      np.clip([start, end], 0.0, session.duration)]))
    for t in times:
        f = session.evaluate(float(t))
        low = float(f.world_pos[:, 1].min())
        if _skeleton_shown(session, f):
            low = min(low, lowest_point([meta_skeleton_draw(session, f)]))
        for c, cf in zip(session.characters, f.characters):
            if c.mesh is not None and cf.weight > 0:
                low = min(low, float(skin_vertices(c.mesh, cf.skin)[:, 1].min()))
        own = f.w <= 0.0 or f.w >= 1.0
        lows[own] = min(lows[own], low)
    low = lows[True] if np.isfinite(lows[True]) else lows[False]
    return (float(low) if np.isfinite(low) else 0.0), float(max(sizes))


@lru_cache(maxsize=16)
def _end_bones(meta) -> tuple:
    """The meta-skeleton's End Site bones as ``(joint (K,), offset at w=0 (K, 3),
    offset at w=1 (K, 3))`` in the meta joint's frame.  A meta joint with one
    End Site on each side draws one tip morphing from A's to B's; any other End
    Site grows from (or shrinks to) nothing on the side that lacks it, as
    one-side bones do."""
    sk = meta.skeleton
    e = np.asarray(sk.end_parents, np.int64)
    off = np.asarray(sk.end_offsets, np.float64).reshape(-1, 3)
    side = (np.arange(len(e)) >= len(meta.a.end_parents)).astype(np.int64)
    M = sk.num_joints
    ca = np.bincount(e[side == 0], minlength=M)
    cb = np.bincount(e[side == 1], minlength=M)
    single = (ca == 1) & (cb == 1)
    ia = np.nonzero((side == 0) & single[e])[0]          # A's tips that have one B partner
    ib_of = np.full(M, -1, np.int64)
    ib_of[e[(side == 1) & single[e]]] = np.nonzero((side == 1) & single[e])[0]
    ib = ib_of[e[ia]]
    rest = np.nonzero(~single[e])[0]
    zero = np.zeros_like(off[rest])
    joint = np.concatenate([e[ia], e[rest]])
    o0 = np.concatenate([off[ia], np.where((side[rest] == 0)[:, None], off[rest], zero)])
    o1 = np.concatenate([off[ib], np.where((side[rest] == 1)[:, None], off[rest], zero)])
    return joint, o0, o1


def meta_skeleton_draw(session, f, color=A_COLOR) -> SkeletonDraw:
    """The meta-skeleton of Session frame ``f`` as drawn, End Site bones included
    (their offsets lerped with ``w``, see :func:`_end_bones`)."""
    joint, o0, o1 = _end_bones(session.meta)
    w = float(f.w)
    off = (1.0 - w) * o0 + w * o1
    world = np.asarray(f.world)
    ends = world[joint, :3, 3] + np.einsum("kij,kj->ki", world[joint, :3, :3], off)
    return SkeletonDraw(f.world_pos, session.meta.parents, color=color, end_positions=ends, end_parents=joint,
                        highlight=getattr(f, "limited", None))  # joints a limit holds


def _skeleton_shown(session, f) -> bool:
    """Whether the meta-skeleton stands in for a character in frame ``f``: a
    character without a mesh that is still (or already) visible.  Once the
    morph has ended on a character with a mesh, its mesh alone is drawn (not
    its bones: a game rig's IK controls and poles lie about its feet)."""
    return any(c.mesh is None and cf.weight > 0.0 for c, cf in zip(session.characters, f.characters))


def character_morph_weights(c, clip_time):
    """``(T,)`` morph-target weights of session character ``c``'s mesh at
    ``clip_time`` seconds of its clip (:attr:`Frame.a_time` / ``b_time``), or
    None (the mesh's defaults): no targets, no weights animation, or no time.
    ``clip_time (N,)`` (a crowd, :attr:`FrameBatch.a_time`): ``(N, T)``, the
    defaults in the rows whose time is NaN (that side unused there)."""
    morph = getattr(c.mesh, "morph", None)
    if morph is None or clip_time is None:
        return None
    for m in (c.motion, getattr(c, "base_motion", None)):
        mw = None if m is None else m.morph_weights
        if mw is not None and mw.shape[1] == morph.count:
            if np.ndim(clip_time) == 0:
                return m.sample_morph(float(clip_time))
            t = np.asarray(clip_time, np.float64)
            unused = np.isnan(t)
            w = m.sample_morph(np.where(unused, 0.0, t))
            return np.where(unused[:, None], np.asarray(morph.default, np.float64), w)
    return None


def surface_morph_weights(session, a_time, b_time):
    """``(TA + TB,)`` morph-target weights of a session's surface meta-mesh
    (:func:`morphplayer.core.meta_morph.meta_weights`: A's clip weights at
    ``a_time``, then B's at ``b_time``; a side not sampled keeps its mesh's
    defaults), or None where neither mesh has targets."""
    from ..core.meta_morph import meta_weights
    ca, cb = session.characters
    return meta_weights(ca.mesh, cb.mesh, character_morph_weights(ca, a_time), character_morph_weights(cb, b_time))


def session_frame(session, t: float, handles: dict | None = None, ground: float = 0.0,
                  scale: float | None = None, skeleton: bool | None = None, morph: str = "dissolve") -> Frame:
    """The :class:`Frame` of ``session`` at timeline time ``t``.

    handles: ``{"a": handle, "b": handle}`` from ``Renderer.add_character``;
    without it the character keys stand in (``bind_handles`` swaps them).
    skeleton: draw the meta-skeleton (default: while a side with no mesh is
    visible, :func:`_skeleton_shown`).
    morph: ``"dissolve"`` (both meshes, dithered) or ``"surface"`` (the
    meta-mesh, handle key :data:`META_KEY`; both characters need meshes).
    """
    f = session.evaluate(float(t))
    chars = []
    if morph == "surface":
        h = META_KEY if handles is None else handles.get(META_KEY)
        if h is not None:
            chars.append(CharacterDraw(h, np.concatenate([f.characters[0].skin, f.characters[1].skin]),
                                       morph=float(f.w),
                                       morph_weights=surface_morph_weights(session, f.a_time, f.b_time)))
    for key, cf, c, complement in (("a", f.characters[0], session.characters[0], False),
                                   ("b", f.characters[1], session.characters[1], True)):
        if c.mesh is None or morph == "surface":
            continue
        h = key if handles is None else handles.get(key)
        if h is not None and cf.weight > 0.0:
            chars.append(CharacterDraw(h, cf.skin, visibility=float(cf.weight), complement=complement,
                                       morph_weights=character_morph_weights(c, f.a_time if key == "a" else f.b_time)))
    skels = []
    if skeleton or (skeleton is None and _skeleton_shown(session, f)):
        w = float(f.w)
        col = tuple((1 - w) * a + w * b for a, b in zip(A_COLOR, B_COLOR))
        skels.append(meta_skeleton_draw(session, f, col))
    return Frame(chars, skels, ground_height=ground, scale=scale,
                 follow=f.world_pos[session.meta.top].copy(), time=float(t))


def batch_frame(session, batch, handles: dict | None = None, ground: float = 0.0,
                scale: float | None = None, morph: str = "dissolve") -> Frame:
    """A crowd: the :class:`Frame` of a ``Session.evaluate_batch`` result
    ``batch`` (N characters, each at its own time) drawn as instances, one
    draw per mesh, each instance with its own pose, visibility, morph weight
    and morph-target weights (its clip's at its own clip time).  ``handles``
    and ``morph`` as :func:`session_frame`; no skeletons, no follow point."""
    chars = []
    w = np.asarray(batch.w, np.float64)
    if morph == "surface":
        h = META_KEY if handles is None else handles.get(META_KEY)
        if h is not None:
            chars.append(CharacterDraw(h, np.concatenate([batch.characters[0].skin, batch.characters[1].skin], 1),
                                       morph=w.astype(np.float32),
                                       morph_weights=surface_morph_weights(session, batch.a_time, batch.b_time)))
    for key, cf, c, t in (("a", batch.characters[0], session.characters[0], batch.a_time),
                          ("b", batch.characters[1], session.characters[1], batch.b_time)):
        if c.mesh is None or morph == "surface":
            continue
        h = key if handles is None else handles.get(key)
        vis = np.asarray(cf.weight, np.float32)
        if h is not None and np.any(vis > 0.0):
            chars.append(CharacterDraw(h, cf.skin, visibility=vis, complement=key == "b",
                                       morph_weights=character_morph_weights(c, t)))
    return Frame(chars, [], ground_height=ground, scale=scale, time=float(np.max(batch.time, initial=0.0)))


def session_frame_fn(session, morph: str = "dissolve"):
    """``times -> [Frame]`` for :func:`morphplayer.render.capture.render_scene`."""
    ground, scale = measure_session(session)
    return lambda times: [session_frame(session, t, None, ground, scale, morph=morph)
                          for t in np.atleast_1d(times)]


def sheet_times(session, before: int = 2, inside: int = 8, after: int = 2) -> list:
    """Contact-sheet times that tell a morph's story: ``before`` frames ahead
    of the window, ``inside`` spread through it, ``after`` past it."""
    start, end = session.window
    d = session.duration
    return ([start * (k + 0.5) / before for k in range(before)]
            + list(np.linspace(start, end, inside))
            + [end + (d - end) * (k + 1) / after for k in range(after)])
