"""GPU side of a skinned mesh's morph targets (see ``shaders/skinned_vert.glsl``).

Deltas go into one RGBA32F texture, uploaded once: texel ``2 (t V + v)``
holds target ``t``'s position delta of vertex ``v`` and the next texel its
normal delta, in rows of :data:`MORPH_ROW` texels.  A texture rather than
vertex attributes or uniforms: glTF puts no bound on the number of targets
(face rigs have 50 and more), vertex attributes run out at 16 and uniform
arrays at a few thousand floats, and one texture layout serves every count.
Weights ``(N, T)`` (one row per instance) go into a small texture, rewritten
only when they change.
"""
from __future__ import annotations

import numpy as np
import moderngl

MORPH_ROW = 4096          # texels per row of the delta texture (as in the shader)
DELTA_UNIT, WEIGHT_UNIT = 2, 3   # texture units (0: joints, 1: base colour)


def pack_deltas(positions: np.ndarray, normals: np.ndarray | None) -> np.ndarray:
    """``(T, V, 3)`` position (and normal) deltas -> ``(rows, MORPH_ROW, 4)``
    float32 texels in the shader's layout (zero padded)."""
    T, V, _ = positions.shape
    tex = np.zeros((T, V, 2, 4), np.float32)
    tex[:, :, 0, :3] = positions
    if normals is not None:
        tex[:, :, 1, :3] = normals
    flat = tex.reshape(-1, 4)
    rows = -(-flat.shape[0] // MORPH_ROW)
    out = np.zeros((rows * MORPH_ROW, 4), np.float32)
    out[:flat.shape[0]] = flat
    return out.reshape(rows, MORPH_ROW, 4)


def pack_weights(weights: np.ndarray, T: int) -> np.ndarray:
    """``(T,)`` or ``(N, T)`` weights -> ``(N, ceil(T/4), 4)`` float32 texels."""
    w = np.asarray(weights, np.float64)
    if w.ndim == 1:
        w = w[None]
    if w.shape[1:] != (T,):
        raise ValueError(f"morph weights have shape {w.shape}, expected (N, {T})")
    out = np.zeros((w.shape[0], -(-T // 4) * 4), np.float32)
    out[:, :T] = w
    return out.reshape(w.shape[0], -1, 4)


class MorphGPU:
    """Delta and weight textures of one character's morph targets.

    morph: :class:`~morphplayer.core.morph_targets.MorphTargets`.
    """

    def __init__(self, ctx: moderngl.Context, morph):
        self.ctx = ctx
        self.count = morph.count
        self.vertices = int(morph.positions.shape[1])
        self.default = np.asarray(morph.default, np.float64)
        d = pack_deltas(np.asarray(morph.positions, np.float32), morph.normals)
        if d.shape[0] > ctx.info.get("GL_MAX_TEXTURE_SIZE", 16384):
            raise ValueError(f"{self.count} morph targets x {self.vertices} vertices do not fit a texture")
        self.deltas = ctx.texture((MORPH_ROW, d.shape[0]), 4, d.tobytes(), dtype="f4")
        self.deltas.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.weights_tex = None
        self._last = None
        self.weights = self.default[None]   # what was uploaded last, (N, T) float64

    def upload(self, weights, n: int) -> None:
        """Weights ``(T,)``/``(N, T)`` (None: the defaults) for ``n`` instances."""
        w = self.default if weights is None else np.asarray(weights, np.float64)
        w = np.broadcast_to(w, (n, self.count)) if w.ndim == 1 else w
        if np.isnan(w).any():   # instances merged without weights (renderer): their defaults
            w = np.where(np.isnan(w), self.default, w)
        texels = pack_weights(w, self.count)
        if texels.shape[0] != n:
            raise ValueError(f"morph weights for {texels.shape[0]} instances, the pose has {n}")
        if self.weights_tex is None or self.weights_tex.size != (texels.shape[1], n):
            if self.weights_tex is not None:
                self.weights_tex.release()
            self.weights_tex = self.ctx.texture((texels.shape[1], n), 4, dtype="f4")
            self.weights_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._last = None
        if self._last is None or not np.array_equal(self._last, texels):
            self.weights_tex.write(texels.tobytes())
            self._last = texels
        self.weights = np.array(w, np.float64)

    def bind(self, prog) -> None:
        self.deltas.use(DELTA_UNIT)
        self.weights_tex.use(WEIGHT_UNIT)
        for name, v in (("u_morph_deltas", DELTA_UNIT), ("u_morph_weights", WEIGHT_UNIT),
                        ("u_morph_count", self.count), ("u_morph_vertices", self.vertices)):
            if name in prog:
                prog[name].value = v

    def release(self) -> None:
        for t in (self.deltas, self.weights_tex):
            if t is not None:
                t.release()
        self.deltas = self.weights_tex = None


def bind_none(prog) -> None:
    """A character without targets: the shader's morph loop runs 0 times."""
    if "u_morph_count" in prog:
        prog["u_morph_count"].value = 0
