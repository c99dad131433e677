"""Skinned meshes and the numpy reference of linear blend skinning.

``SkinnedMesh`` shapes (V vertices, T triangles, K influences per vertex,
usually 4; J joints of ``skeleton``):
- ``positions (V, 3)`` float32/64 bind-pose positions, in the skeleton's space;
- ``normals (V, 3)`` or None; ``uvs (V, 2)`` or None;
- ``triangles (T, 3)`` int32 vertex indices, counter-clockwise front faces;
- ``joints (V, K)`` int joint indices into ``skeleton``; ``weights (V, K)``
  float, rows summing to 1;
- ``inverse_bind (J, 4, 4)`` row-major: maps bind-pose world space to each
  joint's local space (so ``world(j) @ inverse_bind[j]`` is the identity at
  the bind pose);
- ``base_color (4,)`` RGBA factor in 0..1; ``texture`` optional ``(H, W, 4)``
  uint8 base-colour image, row 0 the image's top row; ``uvs`` follow glTF
  (``(0, 0)`` is the image's top-left corner); uploading row 0 first makes
  OpenGL's ``t = 0`` the top row, so the renderer uses glTF UVs unchanged.
- ``parts``: where the mesh has several materials (glTF primitives or
  meshes of one skin, a Mixamo body and its eyes), one :class:`MeshPart` per
  run of triangles drawn with one material, in triangle order, covering all
  triangles; empty for a single material, which ``base_color`` /
  ``texture`` / ``double_sided`` then describe (and which edits of those
  fields, e.g. a tint, change).  :meth:`SkinnedMesh.material_parts` gives the
  runs either way.
- loaders keep positions/normals/uvs/weights float32, triangles and joints
  int32, inverse_bind float64.

The renderer's vertex shader computes the same thing as
:func:`skin_vertices`; tests compare the two.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fk import fk, fk_affine
from .skeleton import Skeleton
from .quat import quat_to_mat3

__all__ = ["SkinnedMesh", "MeshPart", "world_affine", "affine_from_linear", "skinning_matrices",
           "skinning_matrices_from_world",
           "blend_matrices", "skin_points", "skin_vertices", "pose_skinning_matrices"]


@dataclass(frozen=True, eq=False)
class MeshPart:
    """Triangles ``first .. first + count - 1`` of a mesh, drawn with one
    material: ``base_color (4,)`` linear RGBA factor, optional ``texture``
    (as :attr:`SkinnedMesh.texture`), ``double_sided``."""
    first: int
    count: int
    base_color: np.ndarray
    texture: np.ndarray | None = None
    double_sided: bool = False


@dataclass(eq=False)
class SkinnedMesh:
    skeleton: Skeleton
    positions: np.ndarray
    triangles: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    inverse_bind: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    base_color: np.ndarray = None
    texture: np.ndarray | None = None
    name: str = ""
    double_sided: bool = False   # draw back faces (glTF material doubleSided)
    parts: tuple = ()            # MeshPart runs where there are several materials
    morph: object = None         # core.morph_targets.MorphTargets, or None

    def __post_init__(self):
        if self.base_color is None:
            self.base_color = np.array([0.8, 0.8, 0.8, 1.0])

    def material_parts(self) -> tuple:
        """The :class:`MeshPart` runs to draw: ``parts``, or one part of all
        triangles with the mesh's own material."""
        if self.parts:
            return tuple(self.parts)
        return (MeshPart(0, int(np.asarray(self.triangles).reshape(-1, 3).shape[0]),
                         np.asarray(self.base_color, np.float64), self.texture, bool(self.double_sided)),)

    @property
    def num_vertices(self) -> int:
        return int(self.positions.shape[0])

    def size(self) -> float:
        """Largest extent of the bind-pose bounding box (a tolerance scale)."""
        p = np.asarray(self.positions, np.float64)
        return float((p.max(0) - p.min(0)).max())


# ---------------------------------------------------------------- skinning
#
# Bone stretch (the meta-mesh, DESIGN.md step 8) plugs in at
# ``skinning_matrices_from_world``: build each joint's *affine* world matrix
# (its rigid world transform times a scale along the bone axis) and pass it
# there.  Everything downstream (``blend_matrices``, ``skin_points``) is
# written for general affine matrices -- normals go through the cofactor
# matrix -- so a non-rigid stretch needs no change here.


def world_affine(world_rot: np.ndarray, world_pos: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """FK result ``(..., J, 4)`` wxyz + ``(..., J, 3)`` -> row-major ``(..., J, 4, 4)``."""
    world_rot = np.asarray(world_rot, dtype=np.float64)
    shape = world_rot.shape[:-1] + (4, 4)
    if out is None:
        out = np.empty(shape)
    out[..., :3, :3] = quat_to_mat3(world_rot)
    out[..., :3, 3] = world_pos
    out[..., 3, :3] = 0.0
    out[..., 3, 3] = 1.0
    return out


def affine_from_linear(world_lin: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """``(..., J, 3, 3)`` linear parts + ``(..., J, 3)`` positions (from
    :func:`~morphplayer.core.fk.fk_affine`) -> row-major ``(..., J, 4, 4)``."""
    world_lin = np.asarray(world_lin, dtype=np.float64)
    out = np.zeros(world_lin.shape[:-2] + (4, 4))
    out[..., :3, :3] = world_lin
    out[..., :3, 3] = world_pos
    out[..., 3, 3] = 1.0
    return out


def skinning_matrices_from_world(world: np.ndarray, inverse_bind: np.ndarray,
                                 out: np.ndarray | None = None) -> np.ndarray:
    """``world @ inverse_bind`` per joint: ``(..., J, 4, 4)``.

    world: ``(..., J, 4, 4)`` affine world matrices (rigid from FK, or
    stretched); inverse_bind: ``(J, 4, 4)``.  ``out`` may be ``world`` itself.
    """
    world = np.asarray(world, dtype=np.float64)
    ib = np.asarray(inverse_bind, dtype=np.float64)
    if world.shape[-3:] != ib.shape or ib.shape[-2:] != (4, 4):
        raise ValueError(f"world matrices {world.shape} do not match inverse_bind {ib.shape}")
    return np.matmul(world, ib, out=out)


def skinning_matrices(world_rot: np.ndarray, world_pos: np.ndarray, inverse_bind: np.ndarray,
                      out: np.ndarray | None = None) -> np.ndarray:
    """Skinning matrices ``world(j) @ inverse_bind[j]``: ``(..., J, 4, 4)``.

    world_rot ``(..., J, 4)`` wxyz and world_pos ``(..., J, 3)`` are an FK
    result (:func:`morphplayer.core.fk.fk`) in the skeleton's space;
    inverse_bind ``(J, 4, 4)`` row-major.  Vectorised over all leading axes
    (frames); ``out`` an optional ``(..., J, 4, 4)`` float64 buffer.

    Since the world matrices are rigid (last row ``0 0 0 1``) the product is
    done on the top three rows only: ``R @ IB[:3] + p * IB[3]``.
    """
    world_rot = np.asarray(world_rot, dtype=np.float64)
    world_pos = np.asarray(world_pos, dtype=np.float64)
    ib = np.asarray(inverse_bind, dtype=np.float64)
    J = world_rot.shape[-2]
    if world_rot.shape[-1] != 4 or world_pos.shape != world_rot.shape[:-1] + (3,) or ib.shape != (J, 4, 4):
        raise ValueError(f"shapes world_rot {world_rot.shape}, world_pos {world_pos.shape}, "
                         f"inverse_bind {ib.shape} do not agree (need (...,J,4), (...,J,3), (J,4,4))")
    shape = world_rot.shape[:-1] + (4, 4)
    if out is None:
        out = np.empty(shape)
    elif out.shape != shape:
        raise ValueError(f"out has shape {out.shape}, expected {shape}")
    r = quat_to_mat3(world_rot)
    np.matmul(r, ib[:, :3, :], out=out[..., :3, :])
    out[..., :3, :] += world_pos[..., :, None] * ib[:, 3, None, :]
    out[..., 3, :] = ib[:, 3, :]
    return out


def blend_matrices(joints: np.ndarray, weights: np.ndarray, skin_mats: np.ndarray) -> np.ndarray:
    """Per-vertex blended matrices ``sum_k w[v,k] * skin_mats[..., joints[v,k]]``.

    joints ``(V, K)`` int, weights ``(V, K)``, skin_mats ``(..., J, 4, 4)``.
    Returns the top three rows, ``(..., V, 3, 4)``.  The loop runs over the K
    influences (4 or 8), so memory is ``V x 12`` per leading index, never
    ``V x K x 12``.
    """
    skin_mats = np.asarray(skin_mats, dtype=np.float64)
    joints = np.asarray(joints)
    weights = np.asarray(weights, dtype=np.float64)
    top = skin_mats[..., :3, :]
    acc = None
    for k in range(joints.shape[1]):
        term = top[..., joints[:, k], :, :] * weights[:, k, None, None]
        acc = term if acc is None else np.add(acc, term, out=acc)
    return acc


def skin_points(positions: np.ndarray, joints: np.ndarray, weights: np.ndarray,
                skin_mats: np.ndarray, normals: np.ndarray | None = None):
    """Linear blend skinning of bare arrays.

    positions ``(V, 3)``; joints/weights ``(V, K)``; skin_mats ``(..., J, 4, 4)``.
    Returns skinned positions ``(..., V, 3)`` float64, or ``(positions,
    normals)`` when ``normals (V, 3)`` is given.  Normals are transformed by the
    cofactor of each blended 3x3 matrix (the inverse transpose up to a positive
    factor where the determinant is positive), then normalised: exact for any
    affine skinning matrix, including a non-uniform bone stretch.
    """
    m = blend_matrices(joints, weights, skin_mats)
    p = np.asarray(positions, dtype=np.float64)
    pos = np.einsum("...vij,vj->...vi", m[..., :3], p) + m[..., 3]
    if normals is None:
        return pos
    a0, a1, a2 = m[..., :, 0], m[..., :, 1], m[..., :, 2]  # columns, (..., V, 3)
    n = np.asarray(normals, dtype=np.float64)
    # cof(A) has columns a1 x a2, a2 x a0, a0 x a1.
    nrm = (np.cross(a1[..., :3], a2[..., :3]) * n[:, 0:1]
           + np.cross(a2[..., :3], a0[..., :3]) * n[:, 1:2]
           + np.cross(a0[..., :3], a1[..., :3]) * n[:, 2:3])
    length = np.linalg.norm(nrm, axis=-1, keepdims=True)
    nrm /= np.where(length > 0.0, length, 1.0)
    return pos, nrm


def skin_vertices(mesh: SkinnedMesh, skin_mats: np.ndarray, with_normals: bool = False):
    """Skin ``mesh`` with ``skin_mats (..., J, 4, 4)`` (from :func:`skinning_matrices`).

    Returns positions ``(..., V, 3)``, or ``(positions, normals)`` when
    ``with_normals`` (normals None if the mesh has none).  The GPU shader
    computes the same thing; tests compare the two.
    """
    J = mesh.skeleton.num_joints
    if np.shape(skin_mats)[-3:] != (J, 4, 4):
        raise ValueError(f"skin_mats has shape {np.shape(skin_mats)}, expected (..., {J}, 4, 4)")
    if not with_normals:
        return skin_points(mesh.positions, mesh.joints, mesh.weights, skin_mats)
    if mesh.normals is None:
        return skin_points(mesh.positions, mesh.joints, mesh.weights, skin_mats), None
    return skin_points(mesh.positions, mesh.joints, mesh.weights, skin_mats, mesh.normals)


def pose_skinning_matrices(mesh: SkinnedMesh, local_rot: np.ndarray, root_pos: np.ndarray,
                           local_pos: np.ndarray | None = None, out: np.ndarray | None = None,
                           local_scale: np.ndarray | None = None) -> np.ndarray:
    """FK of a pose (or frames) of ``mesh.skeleton`` then :func:`skinning_matrices`.

    local_scale ``(..., J, 3)`` (a Motion's animated scale) makes the world
    matrices affine (:func:`~morphplayer.core.fk.fk_affine`): the mesh a
    joint carries scales with it, as glTF skins it.  None: the rigid path."""
    if local_scale is None:
        wr, wp = fk(mesh.skeleton, local_rot, root_pos, local_pos)
        return skinning_matrices(wr, wp, mesh.inverse_bind, out=out)
    _, wp, lin = fk_affine(mesh.skeleton, local_rot, root_pos, local_pos, local_scale)
    return skinning_matrices_from_world(affine_from_linear(lin, wp), mesh.inverse_bind, out=out)


def mesh_joint_map(mesh: SkinnedMesh, skeleton: Skeleton, who: str, where="<character>") -> np.ndarray:
    """``(J_mesh,)`` int64: the index in ``skeleton`` of each joint of
    ``mesh.skeleton``, matched by name -- how a mesh is bound to a motion (the
    player's characters and the single-clip scenes alike).

    InputError at ``where`` naming ``who`` (and the first missing joints)
    when the mesh has a joint the skeleton lacks."""
    from ..errors import InputError
    names = skeleton.index
    missing = [n for n in mesh.skeleton.names if n not in names]
    if missing:
        shown = ", ".join(repr(n) for n in missing[:4]) + (" ..." if len(missing) > 4 else "")
        raise InputError(where, f"{who}: the mesh has joints the motion lacks: {shown}")
    return np.array([names[n] for n in mesh.skeleton.names], np.int64)
