"""What one evaluation of the morph returns (:class:`RigOutput`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RigOutput"]


@dataclass
class RigOutput:
    """One evaluation of N characters (meta joint order; K_s skinned joints of side s).

    world ``(N, M, 4, 4)`` meta world matrices; length ``(N, M)`` bone lengths
    (the root's is 0); skin ``[(N, K_A, 4, 4), (N, K_B, 4, 4)]`` skinning
    matrices; sigma ``[(N, K_A), (N, K_B)]`` the uniform scale in each.
    """
    world: np.ndarray
    length: np.ndarray
    skin: list
    sigma: list
