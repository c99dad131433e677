"""What a morph :class:`~.session.Session` evaluates to: :class:`Frame` (one
time), :class:`FrameBatch` (a crowd, each at its own time) and their
per-character :class:`CharacterFrame`.  Shapes and conventions in each
class; ``M`` is the meta-skeleton's joint count, ``J`` a mesh's."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.quat import mat3_to_quat

__all__ = ["CharacterFrame", "Frame", "FrameBatch"]


@dataclass
class CharacterFrame:
    """One character in a frame.

    skin: ``(J, 4, 4)`` skinning matrices in its mesh's joint order (its
    skeleton's without a mesh); sigma ``(J,)``: the uniform scale of each
    joint (1 on its own side, shrinking parts -> 0); weight: its dissolve
    weight (A: ``1 - w``, B: ``w``).
    """
    skin: np.ndarray
    sigma: np.ndarray
    weight: float


@dataclass
class Frame:
    """What :meth:`Session.evaluate` returns for one time.

    time: timeline seconds; w: morph weight; a_time / b_time: the clip times
    sampled (seconds, after looping or clamping), None for a clip not shown
    (``w`` = 1 / 0); world: ``(M, 4, 4)`` meta-skeleton world matrices (meta
    joint order, :attr:`Session.meta`); bone_length ``(M,)``: each meta
    joint's bone (from its parent) now, ``lerp(len_A, len_B, w)``;
    characters: ``(A, B)`` :class:`CharacterFrame` s; limited: ``(M,)`` bool,
    the meta joints held by a joint limit in this frame (None: none were).
    """
    time: float
    w: float
    a_time: float | None
    b_time: float | None
    world: np.ndarray
    bone_length: np.ndarray
    characters: tuple
    limited: np.ndarray | None = None

    @property
    def world_pos(self) -> np.ndarray:
        """``(M, 3)`` meta joint positions."""
        return self.world[..., :3, 3]

    @property
    def world_rot(self) -> np.ndarray:
        """``(M, 4)`` meta joint world rotations, wxyz (computed on access)."""
        return mat3_to_quat(self.world[..., :3, :3])

    @property
    def phase(self) -> str:
        """``"a"`` before the window, ``"b"`` after it, else ``"morph"``."""
        return "a" if self.w <= 0.0 else ("b" if self.w >= 1.0 else "morph")


@dataclass
class FrameBatch:
    """:meth:`Session.evaluate_batch`: N characters, each at its own time.

    Arrays carry a leading ``N``; a_time / b_time are NaN where unused; world
    and bone_length are float64 from the compiled kernel, float32 from the
    numpy crowd path (N > 8, before the kernel is ready or without numba),
    assembled there when first read; characters hold ``skin (N, J, 4, 4)``,
    ``sigma (N, J)`` and ``weight (N,)``.
    """
    time: np.ndarray
    w: np.ndarray
    a_time: np.ndarray
    b_time: np.ndarray
    characters: tuple
    _out: object = field(repr=False, default=None)

    @property
    def world(self) -> np.ndarray:
        return self._out.world

    @property
    def bone_length(self) -> np.ndarray:
        return self._out.length
