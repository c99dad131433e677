"""GPU side of the surface meta-mesh (:class:`morphplayer.core.meta_mesh.MetaMesh`):
its vertex buffers, material runs and joint texture, drawn with
``shaders/surface_vert.glsl`` and ``skinned_frag.glsl`` (``SURFACE``).

The joint texture holds A's skinning matrices then B's (linear-blend layout,
3 texels per joint, one row per instance); ``CharacterDraw.skin`` for a
meta-mesh is that concatenation ``(JA + JB, 4, 4)`` and ``CharacterDraw.morph``
the weight ``w``.  At ``w = 0`` only A's runs are drawn, solid (the picture
is A's); at ``w = 1`` only B's; in between both, A's dithered out by
``1 - w`` and B's in by ``w`` with the complementary pattern.
``CharacterDraw.morph_weights`` ``(TA + TB,)`` (or ``(N, ...)``), A's then
B's, are the meshes' morph-target weights (:mod:`morphplayer.core.meta_morph`;
deltas and weights in :class:`~.skinned_morph.MorphGPU`'s textures).
"""
from __future__ import annotations

import numpy as np
import moderngl

from . import skinning_data as sd
from .ground import blobs_for
from ..core.meta_morph import meta_morphed_rest
from .skinned_mesh import feedback_positions, set_material, texture_uploader
from .skinned_morph import MorphGPU, bind_none

__all__ = ["SurfaceMeshGPU", "split_skin"]


def split_skin(mm, skin: np.ndarray):
    """``(..., JA + JB, 4, 4)`` -> A's ``(..., JA, 4, 4)`` and B's ``(..., JB, 4, 4)``."""
    ja = mm.num_joints[0]
    return skin[..., :ja, :, :], skin[..., ja:, :, :]


class SurfaceMeshGPU:
    """One meta-mesh's GPU resources; owned and released by its Renderer.

    programs: ``{dissolve (bool): program}``; feedback_program: the vertex
    stage alone with ``v_world`` captured."""

    skinning = "linear"

    def __init__(self, ctx: moderngl.Context, mm, programs: dict, feedback_program):
        self.ctx = ctx
        self.mesh = mm
        self.num_joints = int(sum(mm.num_joints))
        self.texels = sd.LINEAR_TEXELS
        self.size = float(mm.size)
        # Bind-pose joint positions per side: a skinning matrix maps them to
        # the posed joints, which place the blob shadows.
        self.bind_joint_pos = tuple(sd.bind_matrices(ib)[:, :3, 3].copy() for ib in mm.inverse_bind)
        pos = mm.positions
        jb = mm.joints[1].astype(np.int64) + mm.num_joints[0]
        data = [("a_position", pos[0], "3f"), ("a_position_b", pos[1], "3f"),
                ("a_normal", mm.normals[0], "3f"), ("a_normal_b", mm.normals[1], "3f"),
                ("a_weights", mm.weights[0], "4f"), ("a_weights_b", mm.weights[1], "4f"),
                ("a_uv", mm.uv, "2f"), ("a_other_color", mm.other_color, "3f"),
                ("a_side", mm.side.astype(np.float32)[:, None], "1f")]
        self._buffers = [(ctx.buffer(np.ascontiguousarray(a, "f4").tobytes()), fmt, name) for name, a, fmt in data]
        self._buffers += [(ctx.buffer(np.ascontiguousarray(mm.joints[0], "i4").tobytes()), "4i", "a_joints"),
                          (ctx.buffer(np.ascontiguousarray(jb, "i4").tobytes()), "4i", "a_joints_b")]
        tri = np.asarray(mm.triangles, np.int64)
        self._ibo = ctx.buffer(tri.astype("u4").tobytes())
        self.instance_capacity = 0
        self.joint_tex = self._w = None
        self._last = None
        self._bound_data = None   # bounds(): per side sparse weights
        self._programs = programs
        self._feedback_program = feedback_program
        self.vaos = {}
        self.feedback_vao = None
        textures = {}
        # same upload as a character's own texture (mipmapped, sRGB data)
        upload_texture = texture_uploader(ctx, textures)
        self.parts = [(3 * first, 3 * count, tuple(float(x) for x in np.r_[np.ravel(color)[:3], 1.0][:4]),
                       upload_texture(tex), ds, side, flat)
                      for first, count, color, tex, ds, side, flat in mm.parts]
        self._textures = list(textures.values())
        # Both meshes' morph targets (None without): blended in the vertex shader.
        self.morph = None if getattr(mm, "morph", None) is None else MorphGPU(ctx, mm.morph)
        self._ensure_instances(1)
        self.w = np.zeros(1, np.float32)

    # --------------------------------------------------------------- setup
    def _vertex_array(self, prog, ibo):
        content = [(buf, fmt, name) for buf, fmt, name in self._buffers if name in prog]
        if "a_w" in prog:
            content.append((self._w, "1f/i", "a_w"))
        return self.ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=4)

    def _ensure_instances(self, n: int) -> None:
        if n <= self.instance_capacity:
            return
        if self.joint_tex is not None:
            self.joint_tex.release()
            self._w.release()
        self.joint_tex = self.ctx.texture((self.texels * self.num_joints, n), 4, dtype="f4")
        self.joint_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._w = self.ctx.buffer(reserve=4 * n)
        self.instance_capacity = n
        self._last = None
        for v in self.vaos.values():
            v.release()
        self.vaos = {d: self._vertex_array(self._programs[d], self._ibo) for d in (False, True)}
        if self.feedback_vao is not None:
            self.feedback_vao.release()
            self.feedback_vao = None

    # ---------------------------------------------------------------- pose
    def upload(self, skin: np.ndarray, w, morph_weights=None) -> int:
        """Write the pose ``(JA + JB, 4, 4)`` / ``(N, JA + JB, 4, 4)``, the
        morph weight ``w`` (a float or ``(N,)``) and the morph-target weights
        ``(TA + TB,)``/``(N, TA + TB)`` (None: the meshes' defaults); returns
        the instance count."""
        skin = np.asarray(skin, np.float64)
        if skin.ndim == 3:
            skin = skin[None]
        if skin.shape[1:] != (self.num_joints, 4, 4):
            raise ValueError(f"skin has shape {skin.shape}, expected (N, {self.num_joints}, 4, 4) for the meta-mesh")
        n = skin.shape[0]
        self._ensure_instances(n)
        texels = sd.pack_linear(skin)
        if self._last is None or self._last.shape != texels.shape or not np.array_equal(self._last, texels):
            self.joint_tex.write(texels.tobytes(), viewport=(0, 0, texels.shape[1], n))
            self._last = texels
        self.w = np.clip(np.broadcast_to(np.asarray(w, np.float32), (n,)), 0.0, 1.0).astype(np.float32)
        self._w.write(self.w.tobytes())
        if self.morph is not None:
            self.morph.upload(morph_weights, n)
        return n

    def _bind_morph(self, prog) -> None:
        if self.morph is None:
            bind_none(prog)
            return
        self.morph.bind(prog)
        if "u_morph_split" in prog:
            prog["u_morph_split"].value = int(self.mesh.morph_split)

    @property
    def dissolving(self) -> bool:
        """Whether the dithered program is needed: some instance is inside the
        morph, or instances sit at different ends (a side shown in one must
        be discarded in the other)."""
        return bool(np.any((self.w > 0.0) & (self.w < 1.0)) or self.w.min() != self.w.max())

    def shadow_blobs(self, skin: np.ndarray, ground: float, scale: float) -> np.ndarray:
        """Blob shadows of both sides' posed joints, A's fading with ``1 - w``
        and B's with ``w`` (as the dissolve's two characters)."""
        skin = np.asarray(skin, np.float64).reshape((-1, self.num_joints, 4, 4))
        out = []
        for s, (part, bind) in enumerate(zip(split_skin(self.mesh, skin), self.bind_joint_pos)):
            pts = np.einsum("njab,jb->nja", part[..., :3, :3], bind) + part[..., :3, 3]
            sk = self.mesh.skeletons[s]
            parents = sk.parents if sk is not None and sk.num_joints == bind.shape[0] else None
            out.append(blobs_for(pts, parents, ground, scale, self.w if s else 1.0 - self.w))
        return np.concatenate(out)

    # ---------------------------------------------------------------- draw
    def draw(self, progs: dict, instances: int, setup) -> None:
        """Draw the visible material runs: ``setup(prog, complement)`` binds a
        program's frame uniforms; runs of a side at visibility 0 are skipped."""
        wmin, wmax = float(self.w.min()), float(self.w.max())
        dissolve = self.dissolving
        prog = progs[dissolve]
        self.joint_tex.use(0)
        for first, count, color, texture, double_sided, side, flat in self.parts:
            if (side == 0 and wmin >= 1.0) or (side == 1 and wmax <= 0.0):
                continue
            setup(prog, side == 1)
            prog["u_joints"].value = 0
            self._bind_morph(prog)
            if "u_flat" in prog:
                prog["u_flat"].value = flat
            set_material(prog, color, texture)
            if not double_sided:
                self.ctx.enable(moderngl.CULL_FACE)
            self.vaos[dissolve].render(moderngl.TRIANGLES, vertices=count, first=first, instances=instances)
            self.ctx.disable(moderngl.CULL_FACE)

    MAX_BOUND_INSTANCES = 4  # as SkinnedMeshGPU: more, no vertex bound

    def bounds(self, skin: np.ndarray, stretch: np.ndarray | None = None, w=None):
        """``(2V, 3)`` world positions holding every vertex under the poses
        ``skin`` ``(JA + JB, 4, 4)``/``(N, ...)`` whatever the morph weight: each
        vertex's two sides skinned on their own (the shader blends the two
        linearly, so the blend lies between them); for the renderer's FXAA
        region (:meth:`SkinnedMeshGPU.bounds`).  None past
        :attr:`MAX_BOUND_INSTANCES` instances.  ``w`` ``(N,)``: the instances'
        morph weights; a side the shader does not read (B at w <= 0, A at
        w >= 1: surface_vert.glsl takes the other alone) is then left out."""
        skin = np.asarray(skin, np.float64)
        if skin.ndim == 3:
            skin = skin[None]
        if skin.shape[0] > self.MAX_BOUND_INSTANCES:
            return None
        if self._bound_data is None:
            # Per side: (V, J) weights as a sparse matrix, so each vertex's
            # blended matrix sum_k w_k M_k is one sparse product (positions only:
            # skin_meta_mesh's normals cost 20x more and are not needed here).
            from scipy.sparse import csr_matrix
            mm, self._bound_data = self.mesh, []
            for s in (0, 1):
                w = np.asarray(mm.weights[s], np.float64)
                j = np.asarray(mm.joints[s], np.int64)
                V, K = w.shape
                nj = int(mm.num_joints[s])
                W = csr_matrix((w.ravel(), (np.repeat(np.arange(V), K), np.clip(j, 0, nj - 1).ravel())),
                               shape=(V, nj))
                self._bound_data.append(W)
        ja = int(self.mesh.num_joints[0])
        out = []
        for i, M in enumerate(skin):
            # the rest positions the shader morphs with this instance's weights
            mw = None if self.morph is None else self.morph.weights[min(i, self.morph.weights.shape[0] - 1)]
            rest = meta_morphed_rest(self.mesh, mw)[0]
            wi = None if w is None else float(np.ravel(w)[min(i, np.size(w) - 1)])
            for side, (W, p, part) in enumerate(zip(self._bound_data, rest, (M[:ja], M[ja:]))):   # each side alone
                if wi is not None and (wi <= 0.0 if side else wi >= 1.0):
                    continue
                S = (W @ part[:, :3, :].reshape(len(part), 12)).reshape(-1, 3, 4)
                out.append(S[..., 0] * p[:, 0:1] + S[..., 1] * p[:, 1:2] + S[..., 2] * p[:, 2:3] + S[..., 3])
        return np.concatenate(out)

    def transform_feedback(self, skin: np.ndarray, w, morph_weights=None) -> np.ndarray:
        """World positions ``(V, 3)`` (``(N, V, 3)`` for ``N`` instances: skin
        ``(N, ...)``, ``w (N,)``, ``morph_weights (N, TA + TB)``) as the vertex
        shader computes them."""
        n = self.upload(skin, w, morph_weights)
        prog = self._feedback_program
        if self.feedback_vao is None:
            self.feedback_vao = self._vertex_array(prog, None)
        self.joint_tex.use(0)
        prog["u_joints"].value = 0
        self._bind_morph(prog)
        out = feedback_positions(self.ctx, self.feedback_vao, self.mesh.num_vertices, n)
        return out if np.ndim(skin) == 4 else out.reshape(-1, 3)

    def release(self) -> None:
        for o in (list(self.vaos.values()) + self._textures + [b for b, _, _ in self._buffers]
                  + [self.feedback_vao, self._ibo, self._w, self.joint_tex]):
            if o is not None:
                o.release()
        self.vaos = {}
        self.feedback_vao = None
        if self.morph is not None:
            self.morph.release()
