"""GPU resources of one skinned character: vertex/index buffers, its base
colour texture and the joint texture its vertex shader reads.

Static data (geometry, weights, texture) is uploaded once, when the character
is added; the joint texture is rewritten only when the pose changes (a
paused player uploads nothing).  Instances of the same character share the
geometry: one texture row per instance, drawn with one instanced call.
"""
from __future__ import annotations

import numpy as np
import moderngl

from ..core.morph_targets import blend_positions

from . import skinning_data as sd
from .skinned_morph import MorphGPU, bind_none

MAX_INFLUENCES = 4


def _influences(joints: np.ndarray, weights: np.ndarray):
    """``(V, K)`` joints/weights -> ``(V, 4)`` int32 / float32 for the shader.

    Fewer than 4 are padded with weight 0; more keep the 4 largest,
    renormalised (glTF allows JOINTS_1; the shader reads 4).
    """
    j = np.asarray(joints, np.int64)
    w = np.asarray(weights, np.float64)
    V, K = w.shape
    if K > MAX_INFLUENCES:
        order = np.argsort(-w, axis=1)[:, :MAX_INFLUENCES]
        j = np.take_along_axis(j, order, 1)
        w = np.take_along_axis(w, order, 1)
    elif K < MAX_INFLUENCES:
        j = np.concatenate([j, np.zeros((V, MAX_INFLUENCES - K), np.int64)], 1)
        w = np.concatenate([w, np.zeros((V, MAX_INFLUENCES - K))], 1)
    s = w.sum(1, keepdims=True)
    w = np.where(s > 0, w / np.where(s > 0, s, 1.0), 0.0)
    return j.astype(np.int32), w.astype(np.float32)


def _rgba(color) -> tuple:
    """A base colour factor as 4 floats (alpha 1 where only RGB is given)."""
    c = np.asarray(color, np.float64).reshape(-1)
    return tuple(float(x) for x in (c[:4] if c.size >= 4 else np.r_[c[:3], 1.0]))


def set_material(prog, color, texture) -> None:
    """One material run's uniforms on ``prog``: ``u_base_color`` (RGBA),
    ``u_has_texture`` and ``u_base_texture`` (texture unit 1), each where the
    program has it."""
    if "u_base_color" in prog:
        prog["u_base_color"].value = color
    if "u_has_texture" in prog:
        prog["u_has_texture"].value = texture is not None
    if texture is not None and "u_base_texture" in prog:
        texture.use(1)
        prog["u_base_texture"].value = 1


def feedback_positions(ctx, vao, V: int, instances: int | None = None) -> np.ndarray:
    """``(V, 3)`` float64: one transform-feedback pass of ``vao`` over ``V``
    points, reading the vertex stage's ``vec3`` output (the tests' view of
    what the shader computes); ``(instances, V, 3)`` for an instanced pass
    (instance by instance, as GL emits them)."""
    n = 1 if instances is None else int(instances)
    out = ctx.buffer(reserve=n * V * 12)
    try:
        if instances is None:
            vao.transform(out, moderngl.POINTS, vertices=V)
        else:
            vao.transform(out, moderngl.POINTS, vertices=V, instances=n)
        got = np.frombuffer(out.read(), np.float32).astype(np.float64)
        return got.reshape(V, 3) if instances is None else got.reshape(n, V, 3)
    finally:
        out.release()


def texture_uploader(ctx, store: dict):
    """``upload(img) -> texture or None``: :func:`gl_texture` once per image
    (an image shared by several material runs is uploaded once), kept in
    ``store`` (``{id(img): texture}``, for releasing)."""
    def upload(img):
        if img is None:
            return None
        if id(img) not in store:
            store[id(img)] = gl_texture(ctx, img)
        return store[id(img)]
    return upload


def gl_texture(ctx, image) -> moderngl.Texture:
    """An sRGB base-colour image ``(H, W[, 3|4])`` uint8 as a mipmapped RGBA8 texture."""
    img = np.ascontiguousarray(np.asarray(image, np.uint8))
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    if img.shape[2] == 3:
        img = np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], 2)
    # Image row 0 is the top, and glTF's v=0 is the top too, so rows go up in
    # order and no flip is needed.
    tex = ctx.texture((img.shape[1], img.shape[0]), 4, img.tobytes())
    tex.build_mipmaps()
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    tex.repeat_x = tex.repeat_y = True
    return tex


def _vertex_normals(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals, for meshes that come without any."""
    n = np.zeros_like(p)
    fn = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    for k in range(3):
        np.add.at(n, tri[:, k], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(ln > 0, n / np.where(ln > 0, ln, 1), (0.0, 1.0, 0.0))


class SkinnedMeshGPU:
    """One character's GPU side; owned and released by its Renderer.

    mesh: :class:`morphplayer.core.skinning.SkinnedMesh`;
    skinning: ``"linear"`` or ``"dual_quaternion"`` (which program and joint
    layout this character uses); programs: ``{"linear": prog, ...}`` (the
    renderer's, shared by all characters).
    """

    def __init__(self, ctx: moderngl.Context, mesh, programs: dict, feedback_programs: dict,
                 skinning: str = "linear"):
        if skinning not in ("linear", "dual_quaternion"):
            raise ValueError(f"skinning must be 'linear' or 'dual_quaternion', not {skinning!r}")
        self.ctx = ctx
        self.mesh = mesh
        self.skinning = skinning
        self.num_joints = int(np.asarray(mesh.inverse_bind).shape[0])
        self.texels = sd.LINEAR_TEXELS if skinning == "linear" else sd.DQ_TEXELS
        self.bind = sd.bind_matrices(mesh.inverse_bind)
        # Joint positions at bind: a skinning matrix maps them to the posed
        # joints, so shadows can be placed without the skeleton.
        self.bind_joint_pos = self.bind[:, :3, 3].copy()
        p = np.asarray(mesh.positions, np.float64)
        self.center = 0.5 * (p.min(0) + p.max(0))
        self.size = float(max((p.max(0) - p.min(0)).max(), 1e-9))
        tri = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)
        # Without normals glTF asks for flat shading: the fragment shader
        # takes facet normals from derivatives (u_flat); these are unused then.
        self.flat = mesh.normals is None
        nrm = mesh.normals if mesh.normals is not None else _vertex_normals(p, tri)
        uv = mesh.uvs if mesh.uvs is not None else np.zeros((len(p), 2))
        j4, w4 = _influences(mesh.joints, mesh.weights)
        self.joints4, self.weights4 = j4, w4
        self._p64, self._w4 = p, w4.astype(np.float64)
        self._j4 = np.clip(j4, 0, self.num_joints - 1)
        self._wsparse = None
        # Morph targets (None without): deltas blended in the vertex shader.
        self.morph = None if getattr(mesh, "morph", None) is None else MorphGPU(ctx, mesh.morph)

        self._vbo_p = ctx.buffer(p.astype("f4").tobytes())
        self._vbo_n = ctx.buffer(np.asarray(nrm, "f4").tobytes())
        self._vbo_uv = ctx.buffer(np.asarray(uv, "f4").tobytes())
        self._vbo_j = ctx.buffer(j4.tobytes())
        self._vbo_w = ctx.buffer(w4.tobytes())
        self._ibo = ctx.buffer(tri.astype("u4").tobytes())
        self.num_indices = tri.size
        self.instance_capacity = 0
        self._vis = None
        self.joint_tex = None
        self._last = None          # last uploaded texels, to skip unchanged uploads
        self._ensure_instances(1)
        # One draw per material run (a single one for most characters), each
        # with its colour, texture and culling; an image shared by several
        # runs is uploaded once.
        gl_textures = {}
        upload_texture = texture_uploader(ctx, gl_textures)
        self.parts = [(3 * part.first, 3 * part.count, _rgba(part.base_color), upload_texture(part.texture),
                       bool(part.double_sided)) for part in mesh.material_parts()]
        self._textures = list(gl_textures.values())
        self._programs = programs
        self.vaos = {}
        self._build_vaos()
        self.feedback_vao = None
        self._feedback_program = feedback_programs[skinning]

    # --------------------------------------------------------------- setup
    def _vertex_array(self, prog, ibo):
        content = [(self._vbo_p, "3f", "a_position"), (self._vbo_j, "4i", "a_joints"),
                   (self._vbo_w, "4f", "a_weights"), (self._vis, "1f/i", "a_visibility")]
        for buf, fmt, name in ((self._vbo_n, "3f", "a_normal"), (self._vbo_uv, "2f", "a_uv")):
            content.append((buf, fmt, name))
        # Drop attributes the linker optimised away (feedback has no fragment stage).
        content = [c for c in content if c[2] in prog]
        return self.ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=4)

    def _ensure_instances(self, n: int) -> None:
        """Grow the joint texture / visibility buffer to ``n`` instances."""
        if n <= self.instance_capacity:
            return
        cap = max(n, 1)
        width = self.texels * self.num_joints
        if self.joint_tex is not None:
            self.joint_tex.release()
            self._vis.release()
        self.joint_tex = self.ctx.texture((width, cap), 4, dtype="f4")
        self.joint_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._vis = self.ctx.buffer(reserve=4 * cap)
        self.instance_capacity = cap
        self._last = None
        self._vis_last = None
        # The vertex arrays reference the old visibility buffer: rebuild them.
        if getattr(self, "vaos", None):
            self._build_vaos()
        if getattr(self, "feedback_vao", None) is not None:
            self.feedback_vao.release()
            self.feedback_vao = None

    def _build_vaos(self) -> None:
        for v in self.vaos.values():
            v.release()
        self.vaos = {d: self._vertex_array(self._programs[self.skinning, d], self._ibo) for d in (False, True)}

    # ---------------------------------------------------------------- pose
    def pack(self, skin: np.ndarray, stretch: np.ndarray | None = None) -> np.ndarray:
        """Skinning matrices ``(J,4,4)``/``(N,J,4,4)`` -> joint texels ``(N, texels*J, 4)``."""
        skin = np.asarray(skin, np.float64)
        if skin.ndim == 3:
            skin = skin[None]
        if skin.shape[1:] != (self.num_joints, 4, 4):
            raise ValueError(f"skin has shape {skin.shape}, expected (N, {self.num_joints}, 4, 4) "
                             f"for mesh {self.mesh.name!r}")
        skin = sd.apply_stretch(skin, self.bind, stretch)
        return sd.pack_linear(skin) if self.skinning == "linear" else sd.pack_dual_quat(skin)

    def upload(self, skin: np.ndarray, visibility=1.0, stretch: np.ndarray | None = None,
               morph_weights: np.ndarray | None = None) -> int:
        """Write the pose (and per-instance visibility and morph weights
        ``(T,)``/``(N, T)``, None: the mesh's defaults); returns the instance count."""
        texels = self.pack(skin, stretch)
        n = texels.shape[0]
        self._ensure_instances(n)
        if self.morph is not None:
            self.morph.upload(morph_weights, n)
        if self._last is None or self._last.shape != texels.shape or not np.array_equal(self._last, texels):
            self.joint_tex.write(texels.tobytes(), viewport=(0, 0, texels.shape[1], n))
            self._last = texels
        vis = np.broadcast_to(np.asarray(visibility, np.float32), (n,)).copy()
        if self._vis_last is None or not np.array_equal(self._vis_last, vis):
            self._vis.write(vis.tobytes())
            self._vis_last = vis
        return n

    def posed_joint_positions(self, skin: np.ndarray) -> np.ndarray:
        """World positions ``(N, J, 3)`` of the joints under skinning matrices."""
        skin = np.asarray(skin, np.float64)
        if skin.ndim == 3:
            skin = skin[None]
        return np.einsum("njab,jb->nja", skin[..., :3, :3], self.bind_joint_pos) + skin[..., :3, 3]

    MAX_BOUND_INSTANCES = 4  # more: no vertex bound (its cost grows with them)

    def bounds(self, skin: np.ndarray, stretch: np.ndarray | None = None):
        """``(V', 3)`` world positions of every vertex under the poses ``skin``
        ``(J,4,4)``/``(N,J,4,4)`` (and ``stretch``) as the linear-blend shader
        places them (float64 here, float32 there: a caller adds a margin), or
        None: dual-quaternion skinning, or more than
        :attr:`MAX_BOUND_INSTANCES` instances."""
        if self.skinning != "linear":
            return None
        skin = np.asarray(skin, np.float64)
        if skin.ndim == 3:
            skin = skin[None]
        if skin.shape[0] > self.MAX_BOUND_INSTANCES:
            return None
        if self._wsparse is None:  # (V, J) weights: each vertex's blended matrix is one sparse product
            from scipy.sparse import csr_matrix
            V, K = self.joints4.shape
            self._wsparse = csr_matrix((self._w4.ravel(), (np.repeat(np.arange(V), K), self._j4.ravel())),
                                       shape=(V, self.num_joints))
        E = sd.apply_stretch(skin, self.bind, stretch)[..., :3, :].reshape(skin.shape[0], self.num_joints, 12)
        out = []
        for i, M in enumerate(E):
            S = (self._wsparse @ M).reshape(-1, 3, 4)  # sum_k w_k M_k per vertex
            p = self._p64
            if self.morph is not None:   # the weights upload() wrote for this instance
                mw = self.morph.weights[min(i, self.morph.weights.shape[0] - 1)]
                p = blend_positions(p, self.mesh.morph.positions, mw)
            out.append(S[..., 0] * p[:, 0:1] + S[..., 1] * p[:, 1:2] + S[..., 2] * p[:, 2:3] + S[..., 3])
        return np.concatenate(out)

    # ---------------------------------------------------------------- draw
    def bind_textures(self, prog) -> None:
        self.joint_tex.use(0)
        prog["u_joints"].value = 0
        if "u_flat" in prog:
            prog["u_flat"].value = self.flat
        if self.morph is not None:
            self.morph.bind(prog)
        else:
            bind_none(prog)

    def draw(self, prog, instances: int, dissolve: bool = False) -> None:
        """Draw every material run; ``prog`` (the bound skinned program) gets
        each run's ``u_base_color`` / ``u_has_texture`` / ``u_base_texture``."""
        for first, count, color, texture, double_sided in self.parts:
            set_material(prog, color, texture)
            # glTF's default (doubleSided false) is back-face culling; it halves
            # the triangles llvmpipe rasterises, and a half-dissolved closed mesh
            # shows what is behind it rather than its own inside.
            if not double_sided:
                self.ctx.enable(moderngl.CULL_FACE)
            self.vaos[dissolve].render(moderngl.TRIANGLES, vertices=count, first=first, instances=instances)
            self.ctx.disable(moderngl.CULL_FACE)

    def transform_feedback(self, skin: np.ndarray, stretch: np.ndarray | None = None,
                           morph_weights: np.ndarray | None = None) -> np.ndarray:
        """Skinned positions ``(V, 3)`` as the vertex shader computes them
        (transform feedback of ``v_world``), for one pose ``(J, 4, 4)`` (and
        morph weights ``(T,)``, None: the defaults); ``(N, V, 3)`` for ``N``
        instances (``skin (N, J, 4, 4)``, ``morph_weights (N, T)``)."""
        n = self.upload(skin, 1.0, stretch, morph_weights)
        prog = self._feedback_program
        if self.feedback_vao is None:
            self.feedback_vao = self._vertex_array(prog, None)
        self.bind_textures(prog)
        if np.ndim(skin) == 3:
            return feedback_positions(self.ctx, self.feedback_vao, self.mesh.num_vertices)
        return feedback_positions(self.ctx, self.feedback_vao, self.mesh.num_vertices, n)

    def release(self) -> None:
        for o in list(self.vaos.values()) + self._textures + [self.feedback_vao, self._vbo_p, self._vbo_n,
                  self._vbo_uv, self._vbo_j, self._vbo_w, self._ibo, self._vis, self.joint_tex]:
            if o is not None:
                o.release()
        self.vaos = {}
        self.feedback_vao = None
        if self.morph is not None:
            self.morph.release()
