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
  uint8 base-colour image.

The renderer's vertex shader computes the same thing as
:func:`skin_vertices`; tests compare the two.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .skeleton import Skeleton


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

    def __post_init__(self):
        if self.base_color is None:
            self.base_color = np.array([0.8, 0.8, 0.8, 1.0])

    @property
    def num_vertices(self) -> int:
        return int(self.positions.shape[0])

    def size(self) -> float:
        """Largest extent of the bind-pose bounding box (a tolerance scale)."""
        p = np.asarray(self.positions, np.float64)
        return float((p.max(0) - p.min(0)).max())
