"""A clip played on its own: looping poses that keep travelling, and the
skinning matrices of a mesh bound to them.

What a figure that is not morphing shows (the single-clip scenes of
:mod:`morphplayer.io.clip_scene`, drawn by :mod:`morphplayer.render.scene`).
Shapes: ``times (T,)`` seconds; results ``(T, J, ...)`` in the motion's
joint order; quaternions ``w, x, y, z``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fk import fk, fk_affine
from .skinning import affine_from_linear, skinning_matrices, skinning_matrices_from_world


def clip_poses(motion, times: np.ndarray, offset=0.0):
    """``(world_rot, world_pos, world_lin | None)`` ``(T, J, ...)`` of ``motion``
    at ``times``, ``offset (3,)`` added to the root (``world_lin`` only where the
    clip animates scale).

    The clip loops; a clip that travels (a walk) keeps travelling: each loop
    adds the clip's horizontal root displacement, so the figure walks on
    instead of jumping back."""
    m = motion
    D = m.duration
    if D > 0:
        n = np.floor(times / D)
        local_t = times - n * D
    else:
        n, local_t = np.zeros_like(times), np.zeros_like(times)
    lr, rp, lp = m.sample(local_t)
    step = m.root_pos[-1] - m.root_pos[0]
    step[1] = 0.0
    rp = rp + n[:, None] * step + offset
    ls = m.sample_scale(local_t)
    if ls is None:
        return fk(m.skeleton, lr, rp, lp) + (None,)
    return fk_affine(m.skeleton, lr, rp, lp, ls)


def clip_skin(mesh, joint_map: np.ndarray, wr, wp, lin):
    """Skinning matrices ``(T, J_mesh, 4, 4)`` of ``mesh`` (``joint_map``: the
    motion joint of each mesh joint) from a :func:`clip_poses` result (affine
    where the clip animates scale, so the mesh scales as the file says)."""
    j = joint_map
    if lin is None:
        return skinning_matrices(wr[:, j], wp[:, j], mesh.inverse_bind)
    return skinning_matrices_from_world(affine_from_linear(lin[:, j], wp[:, j]), mesh.inverse_bind)


def mesh_root(mesh, skin: np.ndarray) -> np.ndarray:
    """``(T, 3)``: where the root joint of ``mesh`` (joint 0 of its skeleton) is
    posed by skinning matrices ``skin (T, J_mesh, 4, 4)``: the matrix applied
    to its bind position (the point a following camera tracks)."""
    bind0 = np.linalg.inv(mesh.inverse_bind[0])[:3, 3]
    return skin[:, 0, :3, :3] @ bind0 + skin[:, 0, :3, 3]


def clip_morph_weights(motion, mesh, times: np.ndarray):
    """``(T, targets)`` morph weights of ``motion`` at ``times`` (looped as
    :func:`clip_poses`), or None: the clip animates none (the mesh's defaults
    show), or its weights are not for ``mesh``'s targets."""
    morph = getattr(mesh, "morph", None)
    if motion.morph_weights is None or morph is None or motion.morph_weights.shape[1] != morph.count:
        return None
    D = motion.duration
    return motion.sample_morph(times - np.floor(times / D) * D if D > 0 else np.zeros_like(times))


@dataclass
class ClipPlay:
    """A figure playing its clip at ``times (T,)``: ``world_rot (T, J, 4)``,
    ``world_pos (T, J, 3)``, ``world_lin (T, J, 3, 3) | None`` (:func:`clip_poses`),
    ``skin (T, J_mesh, 4, 4) | None`` without a mesh, ``morph_weights
    (T, targets) | None`` (:func:`clip_morph_weights`)."""
    world_rot: np.ndarray
    world_pos: np.ndarray
    world_lin: np.ndarray | None
    skin: np.ndarray | None
    morph_weights: np.ndarray | None


def play_character(c, times: np.ndarray, morph: bool = True) -> ClipPlay:
    """The one evaluation of a single-clip figure (duck-typed: ``motion``,
    ``mesh``, ``joint_map``, ``offset``, as :class:`morphplayer.io.clip_scene.SceneCharacter`)
    at ``times (T,)``, all times at once: what the player's ``ClipSession`` and
    the renderer's frames both read.  ``morph``: also sample the morph weights."""
    wr, wp, lin = clip_poses(c.motion, times, c.offset)
    skin = clip_skin(c.mesh, c.joint_map, wr, wp, lin) if c.mesh is not None else None
    mw = clip_morph_weights(c.motion, c.mesh, times) if morph and c.mesh is not None else None
    return ClipPlay(wr, wp, lin, skin, mw)
