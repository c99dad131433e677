"""Which triangles of a surface morph turn over, and why (issue 12: "in
between no triangle flips or collapses").

A triangle of side ``s`` (0: A's, 1: B's) is a *morph flip* at a frame
where it is inverted in the morph -- its face normal against the sum of its
blended vertex normals, :func:`.meta_mesh.triangle_health`'s test -- while
the side's own skinning at the same pose (``w = s``) has it sound: the
mesh's own folds (a bent knee) are not the morph's.  ``tests/core/
test_surface_flips.py`` counts these; :func:`classify_flips` says, per flip,
what kind it is, so a fix can be chosen for the kind that dominates:

- ``t``: how far the triangle is from its own end (``w`` on A's side,
  ``1 - w`` on B's); ``end``: the partner end itself (``t = 1``, the
  triangle laid on the other surface) is inverted at that pose too;
- ``at_poses``: the triangle's smallest normalised turn (face normal .
  normal sum / lengths, in ``[-1, 1]``) at the same ``w`` over the poses
  the untangling tested (:data:`.surface_morph.UNTANGLE_POSES`): near 1 means
  the flip is a pose the untangling never met, not one it left near the edge;
- ``joints``: ``"same"`` where the corners' own and partner influences
  (weight > :data:`STRONG`) ride the same meta joints, ``"one-sided"``
  where an own influence is on a meta joint the other side lacks (a tail,
  a jaw), ``"other"`` otherwise.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .meta_mesh import MetaMesh, skin_meta_mesh

__all__ = ["FlipRecord", "morph_flip_records", "classify_flips", "turn", "STRONG"]

#: influence weight above which a corner counts as riding a joint
STRONG = 0.05


def turn(mm: MetaMesh, p: np.ndarray, n: np.ndarray, side: int) -> np.ndarray:
    """``(T_side,)`` normalised turn of side ``side``'s triangles at posed
    positions / normals ``p``, ``n (V, 3)`` (:func:`.meta_mesh.skin_meta_mesh`):
    face normal . corner normal sum over both lengths; below 0 inverted."""
    tri = mm.triangles[mm.side[mm.triangles[:, 0]] == side]
    q = p[tri]
    fn = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
    ns = n[tri].sum(1)
    ln = np.linalg.norm(fn, axis=1) * np.linalg.norm(ns, axis=1)
    return np.einsum("tk,tk->t", fn, ns) / np.where(ln > 0, ln, 1.0)


class FlipRecord(NamedTuple):
    """One morph flip: ``frame`` index, ``side``, ``triangle`` (index among
    that side's triangles), ``w`` (morph weight), ``t`` (distance from the
    own end); :func:`classify_flips` fills ``end``, ``at_poses``, ``joints``."""
    frame: int
    side: int
    triangle: int
    w: float
    t: float
    end: bool = False
    at_poses: float = float("nan")
    joints: str = ""


def morph_flip_records(mm: MetaMesh, frames) -> list:
    """The morph flips (module docstring) at ``frames``, each ``(w, skin_a
    (JA, 4, 4), skin_b (JB, 4, 4))`` with ``0 < w < 1``: a list of
    :class:`FlipRecord` with ``end`` set (the partner end inverted at that pose)."""
    out = []
    for k, (w, sa, sb) in enumerate(frames):
        g = skin_meta_mesh(mm, sa, sb, float(w))
        for side in (0, 1):
            bad = turn(mm, *g, side) < 0
            own = turn(mm, *skin_meta_mesh(mm, sa, sb, float(side)), side) < 0
            idx = np.nonzero(bad & ~own)[0]
            if not len(idx):
                continue
            end = turn(mm, *skin_meta_mesh(mm, sa, sb, 1.0 - side), side)[idx] < 0
            t = float(w) if side == 0 else 1.0 - float(w)
            out.extend(FlipRecord(k, side, int(i), float(w), t, bool(e)) for i, e in zip(idx, end))
    return out


def classify_flips(mm: MetaMesh, records: list, poses, mesh_to_meta, paired) -> list:
    """``records`` (:func:`morph_flip_records`) with ``at_poses`` and
    ``joints`` filled in.  poses: the untangling's ``[(skin_a, skin_b, ...)]``
    (:func:`.surface_morph.untangle_skins`); mesh_to_meta: per side ``(J_s,)``
    the meta joint of each mesh joint; paired ``(M,)`` bool: the meta
    joints both sides have."""
    paired = np.asarray(paired, bool)
    tri_of = [mm.triangles[mm.side[mm.triangles[:, 0]] == s] for s in (0, 1)]
    cache = {}
    out = []
    for r in records:
        key = (r.w, r.side)
        if key not in cache:
            cache[key] = np.min([turn(mm, *skin_meta_mesh(mm, p[0], p[1], r.w), r.side) for p in poses], 0)
        v = tri_of[r.side][r.triangle]
        own = _meta_set(mm, r.side, v, mesh_to_meta[r.side])
        partner = _meta_set(mm, 1 - r.side, v, mesh_to_meta[1 - r.side])
        kind = "one-sided" if not paired[list(own)].all() else ("same" if own == partner else "other")
        out.append(r._replace(at_poses=float(cache[key][r.triangle]), joints=kind))
    return out


def _meta_set(mm, s, v, to_meta):
    """Meta joints the side-``s`` influences of vertices ``v`` ride (weight > STRONG)."""
    j, w = mm.joints[s][v], mm.weights[s][v]
    return set(np.asarray(to_meta)[j[w > STRONG]].tolist())
