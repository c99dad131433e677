"""Procedural skinned meshes for render tests (no asset files needed)."""
from __future__ import annotations

import numpy as np

from morphplayer.core.skeleton import Skeleton
from morphplayer.core.skinning import SkinnedMesh


def bending_cylinder(segments: int = 24, rings: int = 16, length: float = 2.0, radius: float = 0.25,
                     color=(0.75, 0.25, 0.2, 1.0)) -> SkinnedMesh:
    """A closed cylinder along +Y with 3 joints (base, middle, tip) and
    smooth weights across the middle joint: bends like an elbow."""
    half = length / 2
    skel = Skeleton(("base", "mid", "tip"), [-1, 0, 1], [[0, 0, 0], [0, half, 0], [0, half, 0]],
                    end_parents=[2], end_offsets=[[0, 0.1, 0]])
    ys = np.linspace(0, length, rings + 1)
    ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(ang) * radius, np.zeros_like(ang), np.sin(ang) * radius], 1)
    pos = np.concatenate([ring + [0, y, 0] for y in ys])
    nrm = np.concatenate([ring / radius for _ in ys])
    tris = []
    for r in range(rings):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            tris += [(a, c, b), (b, c, d)]
    # Caps: a centre vertex each.
    base_c, tip_c = len(pos), len(pos) + 1
    pos = np.concatenate([pos, [[0, 0, 0], [0, length, 0]]])
    nrm = np.concatenate([nrm, [[0, -1, 0], [0, 1, 0]]])
    top = rings * segments
    for s in range(segments):
        tris.append((base_c, s, (s + 1) % segments))
        tris.append((tip_c, top + (s + 1) % segments, top + s))
    y = pos[:, 1]
    # Weight of the upper bone rises smoothly across the middle joint.
    u = np.clip((y - half) / (0.35 * length) + 0.5, 0, 1)
    u = u * u * (3 - 2 * u)
    joints = np.stack([np.zeros(len(y), int), np.ones(len(y), int), np.full(len(y), 2), np.zeros(len(y), int)], 1)
    weights = np.stack([1 - u, u, np.zeros_like(u), np.zeros_like(u)], 1)
    inv_bind = np.tile(np.eye(4), (3, 1, 1))
    inv_bind[1, 1, 3] = -half
    inv_bind[2, 1, 3] = -length
    return SkinnedMesh(skel, pos, np.array(tris, np.int32), joints, weights, inv_bind,
                       normals=nrm, base_color=np.array(color), name="cylinder")


def axis_angle(axis, deg) -> np.ndarray:
    """Unit quaternion (wxyz) rotating ``deg`` degrees about ``axis``."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    h = np.radians(deg) / 2
    return np.concatenate([[np.cos(h)], np.sin(h) * a])


def cylinder_skin(mesh: SkinnedMesh, bend_deg: float, root=(0, 0, 0), twist_deg: float = 0.0) -> np.ndarray:
    """Skinning matrices ``(3, 4, 4)`` bending the middle joint about Z."""
    from morphplayer.core.fk import fk, world_matrices
    from morphplayer.core.quat import qmul
    skel = mesh.skeleton
    rot = np.tile([1.0, 0, 0, 0], (3, 1))
    rot[1] = qmul(axis_angle((0, 0, 1), bend_deg), axis_angle((0, 1, 0), twist_deg))
    wr, wp = fk(skel, rot, np.asarray(root, float))
    return world_matrices(wr, wp) @ mesh.inverse_bind
