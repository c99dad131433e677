"""The surface morph of a :class:`~.morph.MorphRig`: its meta-mesh, built once
per character pair and map (:mod:`.surface_map` for the correspondence,
:mod:`.meta_mesh` for the mesh, :mod:`.surface_cache` on disk).

The common pose the two surfaces are compared in is the rig's blend of both
clips' first frames at ``w = 0.5``: both meshes ride that one meta pose,
their shared bones half-way between A's and B's lengths and one-side parts
half shrunk, so neither figure's proportions dominate.  It depends on the
map, the alignment and both clips only, not on the transition settings, so
moving the window keeps the meta-mesh.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import surface_cache
from .meta_mesh import MetaMesh, build_meta_mesh, vertex_normals
from .skinning import skin_vertices
from .surface_map import SideInput, SurfaceMap, build_surface_map, vertex_regions

__all__ = ["SurfaceMorph", "surface_morph", "MORPH_KINDS", "COMMON_W", "UNTANGLE_POSES", "untangle_skins",
           "mesh_meta_joints"]

#: the two ways the meshes morph (``--morph``, the scene's ``"morph"`` key)
MORPH_KINDS = ("surface", "dissolve")
COMMON_W = 0.5
#: meta poses the partner field is untangled at (:mod:`.surface_untangle`):
#: ``(w, phase)``, phase a fraction of each clip's duration (or ``(w,
#: phase_a, phase_b)``, :func:`untangle_skins`) -- the common
#: pose and two more on the way, so a fold that opens only as the limbs move
#: or the bones change length is seen too
UNTANGLE_POSES = ((COMMON_W, 0.0), (0.25, 1.0 / 3.0), (0.75, 2.0 / 3.0))


@dataclass(eq=False)
class SurfaceMorph:
    """The built meta-mesh, its correspondence, and how it was got
    (``cached``: read from disk; ``seconds``: time to build or read)."""
    mesh: MetaMesh
    map: SurfaceMap
    cached: bool
    seconds: float


def _inputs(rig, meshes, bindings):
    """Both :class:`SideInput` s at the common pose and the meta joint positions."""
    meta = rig.meta
    zero = np.zeros(1)
    lr, _, lp = rig.pose(zero, zero, np.full(1, COMMON_W))
    out = rig.skin_pose(lr, lp, np.full(1, COMMON_W))
    parents = np.asarray(meta.skeleton.parents, np.int64)
    paired = np.asarray([k == "pair" for k in meta.kind])
    if not paired.any():
        paired[0] = True
    sides, skins = [], []
    for s, (mesh, (mjoints, _)) in enumerate(zip(meshes, bindings)):
        node = meta.node_a if s == 0 else meta.node_b
        skin = out.skin[s][0]
        p, n = skin_vertices(mesh, skin, with_normals=True)
        if n is None:
            n = vertex_normals(p, np.asarray(mesh.triangles, np.int64).reshape(-1, 3))
        region = vertex_regions(mesh.joints, mesh.weights, np.asarray(node)[np.asarray(mjoints)], parents, paired)
        sides.append(SideInput(p, n, np.asarray(mesh.triangles, np.int64).reshape(-1, 3), region))
        skins.append(skin)
    return sides, out.world[0, :, :3, 3], parents, paired, skins


def surface_morph(rig, meshes, bindings, use_cache: bool = True) -> SurfaceMorph:
    """The meta-mesh of ``meshes`` ``(mesh_a, mesh_b)`` on ``rig``.

    bindings: per side ``(joints (K,), inverse_bind (K, 4, 4))``, the mesh
    joints' indices in the side's motion skeleton (``Character.skin_binding``).
    With ``use_cache`` the correspondence and the untangled partner data
    (positions, normals and skin weights of the meta-mesh) are read from / written to
    :func:`.surface_cache.cache_dir`."""
    t0 = time.perf_counter()
    (a, b), joint_pos, parents, paired, skins = _inputs(rig, meshes, bindings)
    poses = _untangle_poses(rig)
    key = None
    smap, cached, got = None, False, None
    if use_cache:
        key = surface_cache.cache_key(*(x for m in meshes for x in (m.positions, m.triangles, m.joints, m.weights,
                                                                     m.inverse_bind)),
                                      skins[0], skins[1], a.region, b.region, joint_pos,
                                      *(x for pair in poses for x in pair))
        got = surface_cache.load(key)
        if got is not None and _fits(got, len(a.posed), len(b.posed), len(a.triangles), len(b.triangles),
                                     *(len(m.inverse_bind) for m in meshes)):
            smap, cached = SurfaceMap(**{k: got[k] for k in SurfaceMap.__dataclass_fields__}), True
    if cached:
        # the untangled partner data was cached with the map: the meta-mesh
        # is rebuilt without the search and takes it
        mm = build_meta_mesh(meshes[0], meshes[1], smap)
        mm.positions, mm.normals = got["positions"], got["normals"]
        mm.joints, mm.weights = got["joints"], got["weights"]
    else:
        smap = build_surface_map(a, b, joint_pos, parents, paired)
        mm = build_meta_mesh(meshes[0], meshes[1], smap, pose=poses)
        if key is not None:
            surface_cache.store(key, {**smap.arrays(), "positions": mm.positions, "normals": mm.normals,
                                      "joints": mm.joints, "weights": mm.weights})
    return SurfaceMorph(mm, smap, cached, time.perf_counter() - t0)


def _untangle_poses(rig):
    """The untangling's poses: :func:`untangle_skins` at :data:`UNTANGLE_POSES`."""
    return untangle_skins(rig, UNTANGLE_POSES)


def mesh_meta_joints(meta, bindings) -> tuple:
    """Per side ``(J_s,)``: the meta joint of each mesh joint (``bindings``
    as :func:`surface_morph` takes them)."""
    return tuple(np.asarray(meta.node_a if s == 0 else meta.node_b)[np.asarray(b[0])]
                 for s, b in enumerate(bindings))


def untangle_skins(rig, poses) -> list:
    """Skinning matrix pairs ``[(skin_a, skin_b)]`` at ``poses``, each
    ``(w, phase)`` or ``(w, phase_a, phase_b)`` (a fraction of each clip's
    duration), with the root at the origin, unrotated: a rigid motion of the
    whole figure changes no triangle's turn, and so the re-alignment the
    transition settings pick does not reach the cache key."""
    w = np.array([p[0] for p in poses], np.float64)
    phases = [np.array([p[1 + s] if len(p) > 2 else p[1] for p in poses], np.float64) for s in (0, 1)]
    ta, tb = (ph * float(getattr(m, "duration", 0.0) or 0.0) for ph, m in zip(phases, rig.motions))
    lr, _, lp = rig.pose(ta, tb, w)
    lr, lp = lr.copy(), lp.copy()
    lr[:, 0] = (1.0, 0.0, 0.0, 0.0)
    lp[:, 0] = 0.0
    out = rig.skin_pose(lr, lp, w)
    return [(out.skin[0][k], out.skin[1][k]) for k in range(len(w))]


def _fits(got: dict, va: int, vb: int, ta: int, tb: int, ja: int, jb: int) -> bool:
    """A cached map is used only if its shapes and indices fit the meshes."""
    try:
        return (got["positions"].shape == (2, va + vb, 3) and got["normals"].shape == (2, va + vb, 3)
                and got["joints"].shape == (2, va + vb, 4) and got["weights"].shape == (2, va + vb, 4)
                and got["joints"].dtype == np.int32 and got["weights"].dtype == np.float32
                and got["joints"].min() >= 0 and got["joints"][0].max() < ja and got["joints"][1].max() < jb
                and got["tri_ab"].shape == (va,) and got["bary_ab"].shape == (va, 3)
                and got["tri_ba"].shape == (vb,) and got["bary_ba"].shape == (vb, 3)
                and got["hit_ab"].shape == (va,) and got["hit_ba"].shape == (vb,)
                and 0 <= got["tri_ab"].min() and got["tri_ab"].max() < tb
                and 0 <= got["tri_ba"].min() and got["tri_ba"].max() < ta)
    except (KeyError, ValueError):
        return False
