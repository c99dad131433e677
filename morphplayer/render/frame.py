"""What the renderer is asked to draw in one frame: plain data, no GL.

The renderer computes no animation.  Whoever evaluates the scene (the
player's ``Session.evaluate(t)``, or :func:`morphplayer.render.scene.clip_frames`
until the Session exists) fills a :class:`Frame` with posed skinning matrices,
dissolve weights and skeleton poses; :meth:`Renderer.draw` only draws it.

The meta-mesh dissolve (DESIGN.md, pipeline step 8): mesh A is drawn with
``visibility = 1 - w``, mesh B with ``visibility = w`` and ``complement=True``.
Both use the same ordered-dither threshold per pixel, A keeping the pixels
below it and B (complemented) the others, so where they overlap each pixel
shows exactly one of them: a cross-dissolve with no sorting and no blending.

Handles: a frame source that knows no Renderer (a Session, ``clip_frames``)
puts the character's key (``"a"``/``"b"``) in ``CharacterDraw.handle``; whoever
owns the Renderer swaps keys for handles
(:func:`morphplayer.render.scene.bind_handles`) before drawing.  Several
draws of one handle in a frame are drawn as instances of one draw.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


# The characters' colours, one table for every frame source (the morph's
# skeletons, a single clip's, the UI's labels): A orange, B blue.
A_COLOR = (0.95, 0.62, 0.20, 1.0)
B_COLOR = (0.35, 0.62, 0.98, 1.0)
CHARACTER_COLORS = {"a": A_COLOR, "b": B_COLOR}


@dataclass
class CharacterDraw:
    """One skinned character (or ``N`` instances of it) in a frame.

    handle: what :meth:`Renderer.add_character` returned.
    skin: ``(J, 4, 4)`` or ``(N, J, 4, 4)`` row-major skinning matrices
          ``world(j) @ inverse_bind(j)``, in the mesh's joint order.
    visibility: dissolve amount in 0..1 (1 = solid, 0 = gone), a float or ``(N,)``.
    complement: use the complementary dither pattern (mesh B of a morph).
    stretch: optional ``(J, 4, 4)`` or ``(N, J, 4, 4)`` per-joint matrices in
             each joint's *local* frame, applied before the joint's world
             transform: the skinning matrix becomes
             ``world(j) @ stretch(j) @ inverse_bind(j)``.  The meta-skeleton
             gives a scale along each bone by ``current / rest length``
             (:func:`morphplayer.render.skinning_data.bone_stretch` builds it).
    morph: for a surface meta-mesh (:meth:`Renderer.add_meta_mesh`) the
           morph weight ``w`` (a float or ``(N,)``); ``skin`` is then A's
           skinning matrices followed by B's, ``(JA + JB, 4, 4)``.
    morph_weights: ``(T,)`` or ``(N, T)`` weights of the mesh's morph targets
           (:class:`morphplayer.core.morph_targets.MorphTargets`), None for
           the mesh's default weights.
    """
    handle: object
    skin: np.ndarray
    visibility: float | np.ndarray = 1.0
    complement: bool = False
    stretch: np.ndarray | None = None
    morph: float | np.ndarray | None = None
    morph_weights: np.ndarray | None = None


@dataclass
class SkeletonDraw:
    """A skeleton drawn as octahedral bones and joint spheres.

    positions: ``(J, 3)`` or ``(N, J, 3)`` joint world positions;
    parents: ``(J,)`` parent indices (root -1);
    color: RGBA 0..1; radius: joint sphere radius (None: from bone lengths);
    xray: draw on top of meshes (depth test off) - a debug overlay;
    end_positions ``(E, 3)`` or ``(N, E, 3)``: End Site world positions, each
    drawn as a bone from joint ``end_parents[e]`` (no sphere), so feet and
    paws reach their tips (and the ground measured with them);
    highlight ``(J,)`` bool: joints drawn in ``highlight_color`` (the joints a
    joint limit holds this frame), None for none.
    """
    positions: np.ndarray
    parents: np.ndarray
    color: tuple = (0.95, 0.75, 0.25, 1.0)
    radius: float | None = None
    xray: bool = False
    end_positions: np.ndarray | None = None
    end_parents: np.ndarray | None = None
    highlight: np.ndarray | None = None
    highlight_color: tuple = (0.95, 0.2, 0.15, 1.0)


@dataclass
class Frame:
    """Everything drawn in one frame.

    ground_height: Y of the ground plane (grid and blob shadows).
    scale: a characteristic size of the figures (grid spacing, shadow blur);
           None lets the renderer take it from the meshes / skeletons.
    follow: ``(3,)`` the point a following camera tracks (the root), or None.
    time: seconds, for labels and file names only.
    """
    characters: list = field(default_factory=list)
    skeletons: list = field(default_factory=list)
    ground_height: float = 0.0
    scale: float | None = None
    follow: np.ndarray | None = None
    time: float = 0.0
