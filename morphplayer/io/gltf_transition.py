"""Both characters' meshes in ``transition -o OUT.glb`` (next to the
meta-skeleton and its animation, which :func:`.gltf_write.glb_bytes` writes).

Each side with a mesh becomes its own skinned mesh node with its own skin.
The skin's joints are one helper node per mesh joint, children of one
``<side>_skin`` node at the scene root, animated (LINEAR, one key per frame
of the transition) with the joint's world transform ``W = S @ inv(IB)``
from the player's own evaluation (:meth:`Session.evaluate`: the meta pose,
the bone stretch and the shrink ``sigma`` of one-side parts, all in ``S``).
``W`` is a similarity (rotation, uniform scale, translation), so a TRS holds
it exactly and glTF's ``W @ IBM`` gives back the player's skinning matrix
``S``: any glTF viewer skins the mesh as ``view`` does, to float32.

Why two skinned meshes and not one mesh with a morph target: the surface
morph blends two *skinnings* (A's rest positions on A's weights, B's on B's),
and glTF has one skin per primitive applied after the morph targets, so a
target could only carry the rest shape change under one side's weights -- a
different surface from the one the player shows wherever the weights differ.
Two skinned meshes play exactly in three.js and Blender.  What glTF cannot
say is the dither dissolve (no per-mesh opacity animation either plays):
each mesh shows while it is the dominant side -- A while ``w < 1/2``, B from
``w = 1/2`` on -- and the hidden one's joints are scaled to 0 at one
point, which collapses all its triangles there: they draw nothing.
"""
from __future__ import annotations

import numpy as np

from ..core.quat import mat3_to_quat
from .gltf_write import FLOAT, add_skinned_mesh

__all__ = ["side_tracks", "mesh_extra"]


def side_tracks(skins: np.ndarray, inverse_bind: np.ndarray, visible: np.ndarray):
    """Helper-joint TRS tracks of one side.

    skins ``(F, K, 4, 4)`` skinning matrices per frame; inverse_bind
    ``(K, 4, 4)``; visible ``(F,)`` bool.  Returns ``(translation (F, K, 3),
    rotation (F, K, 4) xyzw sign-continuous, scale (F, K))``: ``W = T R s``
    with ``W = skins @ inv(inverse_bind)``; where not visible ``s`` = 0 and
    every ``T`` the joints' mean.
    """
    W = np.asarray(skins, np.float64) @ np.linalg.inv(np.asarray(inverse_bind, np.float64))
    L = W[..., :3, :3]
    det = np.linalg.det(L)
    s = np.cbrt(np.maximum(det, 0.0))
    ok = s > 1e-12
    R = np.where(ok[..., None, None], L / np.where(ok, s, 1.0)[..., None, None], np.eye(3))
    q = mat3_to_quat(R)[..., [1, 2, 3, 0]]
    # Sign-continuous along the frames, so no interpolator takes the long way.
    d = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([np.ones((1,) + d.shape[1:]), np.cumprod(np.where(d < 0.0, -1.0, 1.0), axis=0)])
    q = q * flips[..., None]
    vis = np.asarray(visible, bool)
    t = W[..., :3, 3].copy()
    # Hidden: every joint scaled to 0 *at one point* (their mean), so every
    # vertex lands there; scaled about their own places the vertices would
    # still span a web between the joints.
    t[~vis] = t[~vis].mean(axis=1, keepdims=True)
    return t, q, np.where(vis[:, None], s, 0.0)


def mesh_extra(sides, names=("A", "B")):
    """``extra`` for :func:`.gltf_write.glb_bytes`: ``sides`` is a list of
    ``(mesh, skins (F, K, 4, 4), visible (F,))`` (a side without a mesh is
    left out); the tracks go into the file's first animation (its time
    accessor is the transition's frames)."""
    def extra(g, blob, scene_nodes):
        import pygltflib as gl
        anim = g.animations[0]
        t_acc = anim.samplers[0].input
        for (mesh, skins, visible), side in zip(sides, names):
            if mesh is None:
                continue
            K = int(np.asarray(mesh.inverse_bind).shape[0])
            tr, rot, sc = side_tracks(skins, mesh.inverse_bind, visible)
            first = len(g.nodes)
            jn = mesh.skeleton.names if mesh.skeleton is not None and mesh.skeleton.num_joints == K else \
                [f"joint{k}" for k in range(K)]
            for k in range(K):
                g.nodes.append(gl.Node(name=f"{side}:{jn[k]}", translation=[float(x) for x in tr[0, k]],
                                       rotation=[float(x) for x in rot[0, k] / np.linalg.norm(rot[0, k])],
                                       scale=[float(sc[0, k])] * 3))
            g.nodes.append(gl.Node(name=f"{side}_skin", children=list(range(first, first + K))))
            root = len(g.nodes) - 1
            ibm = blob.accessor(np.transpose(np.asarray(mesh.inverse_bind, np.float64), (0, 2, 1)), FLOAT, 16)
            g.skins.append(gl.Skin(name=f"{side}_skin", inverseBindMatrices=ibm,
                                   joints=list(range(first, first + K)), skeleton=root))
            node = add_skinned_mesh(g, blob, mesh, len(g.skins) - 1, K)
            g.nodes[node].name = f"{side}:{mesh.name or 'mesh'}"
            scene_nodes += [root, node]
            for k in range(K):
                for path, vals, n in (("translation", tr[:, k], 3), ("rotation", rot[:, k], 4),
                                      ("scale", np.repeat(sc[:, k, None], 3, axis=1), 3)):
                    v = np.asarray(vals, np.float64)
                    if path == "rotation":
                        v = v / np.linalg.norm(v, axis=-1, keepdims=True)
                    anim.samplers.append(gl.AnimationSampler(input=t_acc, output=blob.accessor(v, FLOAT, n),
                                                             interpolation="LINEAR"))
                    anim.channels.append(gl.AnimationChannel(
                        sampler=len(anim.samplers) - 1, target=gl.AnimationChannelTarget(node=first + k, path=path)))
    return extra
