"""Morph targets (glTF "blend shapes") of a skinned mesh: data and the numpy
reference of the GPU blend.

A mesh with ``T`` targets over ``V`` vertices holds position deltas
``positions (T, V, 3)`` and optional normal deltas ``normals (T, V, 3)`` in
the mesh's bind space (the same space as ``SkinnedMesh.positions``).  At a
pose with weights ``w (T,)`` the vertices are

    p'(v) = p(v) + sum_t w[t] * positions[t, v]

and then skinned as usual (glTF 2.0 section 3.7.2.2: morphing comes before
skinning).  Normals get the same sum and are normalised after skinning.

Targets of several mesh nodes of one character are concatenated: node ``n``
owns the slots ``slots[n] = (first, count)``; a vertex of another node has
zero deltas in those slots.  ``default`` ``(T,)`` holds the weights a viewer
shows with no animation (the node's ``weights``, else its mesh's, else 0).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class MorphTargets:
    """positions ``(T, V, 3)`` float32 deltas; normals ``(T, V, 3)`` float32
    or None; default ``(T,)`` float64; names: ``T`` strings (glTF's
    ``mesh.extras.targetNames`` where given, else ``"<node>:<k>"``); slots:
    ``{glTF node index: (first, count)}``."""
    positions: np.ndarray
    normals: np.ndarray | None
    default: np.ndarray
    names: tuple = ()
    slots: dict = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.positions.shape[0])

    def weights_of(self, by_node: dict, frames: int) -> np.ndarray:
        """``(frames, T)`` weights from ``{node: (frames, count)}`` sampled
        channels; slots of nodes without a channel keep their default."""
        out = np.broadcast_to(self.default, (frames, self.count)).copy()
        for node, w in by_node.items():
            if node in self.slots:
                first, n = self.slots[node]
                out[:, first:first + n] = w[:, :n]
        return out


def blend_positions(positions: np.ndarray, deltas: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``positions (V, 3) + sum_t weights[..., t] * deltas[t]`` -> ``(..., V, 3)``
    float64: what the vertex shader does before skinning (also for normals)."""
    w = np.asarray(weights, np.float64)
    d = np.asarray(deltas, np.float64)
    return np.asarray(positions, np.float64) + np.tensordot(w, d, axes=([-1], [0]))


def morphed_points(mesh, weights: np.ndarray | None):
    """``(positions (V, 3), normals (V, 3) | None)`` of ``mesh`` (a
    :class:`~morphplayer.core.skinning.SkinnedMesh`) under morph weights
    ``(T,)``; the mesh's own arrays where it has no targets or ``weights`` is
    None.  Normals are not normalised (skinning normalises them)."""
    m = getattr(mesh, "morph", None)
    if m is None or weights is None:
        return mesh.positions, mesh.normals
    w = np.asarray(weights, np.float64)
    if w.shape != (m.count,):
        raise ValueError(f"morph weights have shape {w.shape}, expected ({m.count},) for mesh {mesh.name!r}")
    p = blend_positions(mesh.positions, m.positions, w)
    n = mesh.normals
    if n is not None and m.normals is not None:
        n = blend_positions(n, m.normals, w)
    return p, n
