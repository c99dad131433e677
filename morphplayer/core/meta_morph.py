"""Morph targets (blend shapes) of the surface meta-mesh (:mod:`.meta_mesh`).

Each side keeps its own character's targets and their weight animation
during the morph: side A's rest positions (``MetaMesh.positions[0]``) move
by A's targets under A's clip weights, side B's by B's under B's.  The
meta-mesh holds one :class:`~.morph_targets.MorphTargets` of ``TA + TB``
targets over its ``V = VA + VB`` vertices, A's first:

- target ``t < TA`` (A's target ``t``) moves side A: on A's own vertices it
  is A's delta, on B's vertices the delta at their partner point on A (the
  hit triangle's corners by barycentric weight, :mod:`.surface_map`);
- target ``TA + k`` (B's target ``k``) moves side B: B's own delta on B's
  vertices, the partner's on A's.

So ``w = 0`` shows A's own morphed skinning exactly and ``w = 1`` B's, and in
between each side's shape carries its blend shapes into the blend.
Weights are ``(TA + TB,)``, A's then B's (:func:`meta_weights`); the split
``TA`` says which side a target moves (``MetaMesh.morph_split``).  Position
and normal deltas are both carried (zero where a side has no normal deltas).
"""
from __future__ import annotations

import numpy as np

from .morph_targets import MorphTargets, blend_positions

__all__ = ["build_meta_morph", "meta_weights", "meta_morphed_rest"]


def _partner_deltas(deltas: np.ndarray, mesh, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """``(T, V, 3)`` deltas of ``mesh`` ``(T, Vm, 3)`` at partner points
    (triangle ``tri (V,)`` of ``mesh``, barycentrics ``bary (V, 3)``)."""
    t3 = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)[np.asarray(tri, np.int64)]   # (V, 3)
    b = np.asarray(bary, np.float64)
    d = np.asarray(deltas, np.float64)
    # corner by corner: a (T, V, 3, 3) gather would be 3x the memory of the result
    return sum(b[None, :, k, None] * d[:, t3[:, k]] for k in range(3))


def _side(mesh, own_first: bool, tri, bary):
    """One side's ``(positions (T, V, 3), normals (T, V, 3) | None, default,
    names)`` over the meta-mesh's vertices (own vertices first where
    ``own_first``, i.e. side A), or None without targets."""
    m = getattr(mesh, "morph", None)
    if m is None or m.count == 0:
        return None
    own_p = np.asarray(m.positions, np.float64)
    part_p = _partner_deltas(own_p, mesh, tri, bary)
    own_n = None if m.normals is None else np.asarray(m.normals, np.float64)
    part_n = None if own_n is None else _partner_deltas(own_n, mesh, tri, bary)
    cat = (lambda a, b: np.concatenate([a, b], 1)) if own_first else (lambda a, b: np.concatenate([b, a], 1))
    return (cat(own_p, part_p), None if own_n is None else cat(own_n, part_n),
            np.asarray(m.default, np.float64), tuple(m.names))


def build_meta_morph(mesh_a, mesh_b, smap):
    """``(MorphTargets over the meta-mesh's vertices, split TA)`` (module
    docstring), or ``(None, 0)`` where neither mesh has targets.  ``smap``:
    the :class:`~.surface_map.SurfaceMap` (``tri_ba``/``bary_ba``: B's
    vertices on A; ``tri_ab``/``bary_ab``: A's on B)."""
    a = _side(mesh_a, True, smap.tri_ba, smap.bary_ba)
    b = _side(mesh_b, False, smap.tri_ab, smap.bary_ab)
    if a is None and b is None:
        return None, 0
    V = mesh_a.num_vertices + mesh_b.num_vertices
    sides = [s for s in (a, b) if s is not None]
    pos = np.concatenate([s[0] for s in sides]).astype(np.float32)
    normals = None
    if any(s[1] is not None for s in sides):
        normals = np.concatenate([np.zeros_like(s[0]) if s[1] is None else s[1] for s in sides]).astype(np.float32)
    assert pos.shape[1] == V
    default = np.concatenate([s[2] for s in sides])
    names = tuple(n for s in sides for n in s[3])
    return MorphTargets(pos, normals, default, names), (0 if a is None else a[0].shape[0])


def meta_weights(mesh_a, mesh_b, wa=None, wb=None):
    """``(TA + TB,)`` meta-mesh weights from each side's ``(TA,)``/``(TB,)``
    (None: that mesh's defaults), or None where neither mesh has targets;
    ``(N, TA + TB)`` where a side gives ``(N, T)`` rows (a crowd)."""
    rows = next((np.shape(w)[:-1] for w in (wa, wb) if w is not None and np.ndim(w) == 2), ())
    parts = []
    for mesh, w in ((mesh_a, wa), (mesh_b, wb)):
        m = getattr(mesh, "morph", None)
        if m is None or m.count == 0:
            continue
        w = np.asarray(m.default if w is None else w, np.float64)
        parts.append(np.broadcast_to(w, rows + (m.count,)))
    return np.concatenate(parts, axis=-1) if parts else None


def meta_morphed_rest(mm, weights):
    """``(positions (2, V, 3), normals (2, V, 3))``: both sides' rest
    positions and normals of meta-mesh ``mm`` with its targets applied under
    ``weights (TA + TB,)`` (None: the defaults), what the vertex shader does
    before skinning; the meta-mesh's own arrays where it has no targets."""
    m = getattr(mm, "morph", None)
    if m is None:
        return mm.positions, mm.normals
    w = np.asarray(m.default if weights is None else weights, np.float64)
    if w.shape != (m.count,):
        raise ValueError(f"morph weights have shape {w.shape}, expected ({m.count},) for the meta-mesh")
    k = int(mm.morph_split)
    out_p, out_n = [], []
    for s, sl in ((0, slice(0, k)), (1, slice(k, m.count))):
        out_p.append(blend_positions(mm.positions[s], m.positions[sl], w[sl]))
        out_n.append(np.asarray(mm.normals[s], np.float64) if m.normals is None
                     else blend_positions(mm.normals[s], m.normals[sl], w[sl]))
    return np.stack(out_p), np.stack(out_n)
