"""Draws Dear ImGui's draw data with moderngl into any framebuffer.

imgui-bundle's own Python backends need PyOpenGL and its C++ backends draw
only into whatever GL state they find; this one uses the project's moderngl
context, so the same code draws the UI into the glfw window's screen
framebuffer and into an offscreen EGL framebuffer (tests, screenshots).

It implements imgui 1.92's "renderer has textures" protocol: imgui hands us
``ImTextureData`` records that want creating / updating / destroying (the
font atlas grows as new glyph sizes are used), and we keep one moderngl
texture per record.  User textures (the 3D view) are registered with
:meth:`ImguiRenderer.register_texture` and shown with ``imgui.image``.

Texture ids given to imgui are the GL names (``texture.glo``), unique per
context.  Its GLSL is ``shaders/imgui_vert.glsl`` and ``imgui_frag.glsl``.
Nothing here is cached at module level.
"""
from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

from . import shaders


class ImguiRenderer:
    """moderngl renderer for one imgui context (the current one when made).

    ctx: the moderngl context the UI is drawn with.
    """

    def __init__(self, ctx: moderngl.Context):
        if not imgui.get_current_context():
            raise RuntimeError("create an imgui context before the ImguiRenderer")
        self.ctx = ctx
        self.prog = shaders.program(ctx, "imgui_vert", "imgui_frag")
        self.prog["u_tex"].value = 0
        self._vbo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self._ibo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self._vao = self._make_vao()
        self._textures: dict[int, moderngl.Texture] = {}   # imgui-owned (font atlas)
        self._user: dict[int, moderngl.Texture] = {}       # registered by the app
        self._opaque: set = set()                          # user textures drawn without blending
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        pio = imgui.get_platform_io()
        size = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 4096))
        pio.renderer_texture_max_width = size
        pio.renderer_texture_max_height = size
        self.draw_calls = 0  # of the last render(), for tests and benchmarks
        self.nearest_font = True
        # Thick lines from geometry, not from textures baked into the atlas, so the
        # atlas can be sampled with nearest filtering (imgui documents this pair).
        imgui.get_io().fonts.flags |= imgui.ImFontAtlasFlags_.no_baked_lines

    def _make_vao(self):
        # 32-bit indices: all draw lists share one vertex buffer per frame, each
        # list's indices offset by where its vertices start.
        return self.ctx.vertex_array(
            self.prog, [(self._vbo, "2f 2f 4f1", "in_pos", "in_uv", "in_col")],
            index_buffer=self._ibo, index_element_size=4)

    # ------------------------------------------------------------ textures
    def register_texture(self, texture: moderngl.Texture, opaque: bool = False) -> imgui.ImTextureRef:
        """Make a moderngl texture drawable with ``imgui.image``; returns its ref.

        opaque: the image has no transparency (the 3D view): its draws skip
        blending, which halves their cost on a software rasteriser."""
        self._user[texture.glo] = texture
        if opaque:
            self._opaque.add(texture.glo)
        else:
            self._opaque.discard(texture.glo)
        return imgui.ImTextureRef(texture.glo)

    def unregister_texture(self, texture: moderngl.Texture) -> None:
        self._user.pop(texture.glo, None)
        self._opaque.discard(texture.glo)

    def _update_textures(self) -> None:
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.ok:
                self._update_texture(tex)

    def _update_texture(self, tex) -> None:
        st = tex.status
        if st == imgui.ImTextureStatus.want_create:
            comps = 4 if tex.format == imgui.ImTextureFormat.rgba32 else 1
            pixels = np.asarray(tex.get_pixels_array())
            t = self.ctx.texture((tex.width, tex.height), comps, pixels.tobytes())
            # Nearest: glyphs land on whole pixels (imgui snaps them) and lines are
            # anti-aliased by geometry (the atlas has no baked lines), so
            # bilinear filtering would only cost (30% of the UI's fill on llvmpipe).
            t.filter = (moderngl.NEAREST, moderngl.NEAREST) if self.nearest_font else (moderngl.LINEAR, moderngl.LINEAR)
            t.repeat_x = t.repeat_y = False
            if comps == 1:  # white with alpha, like the reference backends
                t.swizzle = "111R"
            self._textures[t.glo] = t
            tex.set_tex_id(t.glo)
            tex.status = imgui.ImTextureStatus.ok
        elif st == imgui.ImTextureStatus.want_updates:
            t = self._textures[tex.tex_id]
            bpp = tex.bytes_per_pixel
            full = np.asarray(tex.get_pixels_array()).reshape(tex.height, tex.width * bpp)
            for r in tex.updates:
                block = np.ascontiguousarray(full[r.y:r.y + r.h, r.x * bpp:(r.x + r.w) * bpp])
                t.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
            tex.status = imgui.ImTextureStatus.ok
        elif st == imgui.ImTextureStatus.want_destroy:
            t = self._textures.pop(tex.tex_id, None)
            if t is not None:
                t.release()
            tex.set_tex_id(0)
            tex.status = imgui.ImTextureStatus.destroyed

    # -------------------------------------------------------------- render
    def render(self, draw_data, framebuffer: moderngl.Framebuffer) -> None:
        """Draw ``draw_data`` (from ``imgui.get_draw_data()``) over what
        ``framebuffer`` holds.  Leaves blending and scissoring off."""
        self._update_textures()
        ctx = self.ctx
        dw, dh = draw_data.display_size.x, draw_data.display_size.y
        sx, sy = draw_data.framebuffer_scale.x, draw_data.framebuffer_scale.y
        fb_w, fb_h = int(dw * sx), int(dh * sy)
        self.draw_calls = 0
        if fb_w <= 0 or fb_h <= 0:
            return
        ox, oy = draw_data.display_pos.x, draw_data.display_pos.y
        # Orthographic projection, top-left origin (column-major for GLSL).
        l, r, t, b = ox, ox + dw, oy, oy + dh
        proj = np.array([
            [2.0 / (r - l), 0.0, 0.0, 0.0],
            [0.0, 2.0 / (t - b), 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [(r + l) / (l - r), (t + b) / (b - t), 0.0, 1.0]], "f4")
        self.prog["u_proj"].write(proj.tobytes())

        framebuffer.use()
        ctx.viewport = (0, 0, fb_w, fb_h)
        ctx.enable_only(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA,
                          moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        # One upload per frame for all draw lists: writing a buffer that queued
        # draws still read makes a software rasteriser (llvmpipe) finish them
        # first, so a write per list would flush the frame a dozen times.
        vsize, isize = imgui.VERTEX_SIZE, imgui.INDEX_SIZE
        idx_dtype = np.uint16 if isize == 2 else np.uint32
        lists = [dl for dl in draw_data.cmd_lists if dl.idx_buffer.size() > 0]
        vparts, iparts, starts = [], [], []
        nv_total = ni_total = 0
        for dl in lists:
            nv, ni = dl.vtx_buffer.size(), dl.idx_buffer.size()
            vparts.append(ctypes.string_at(dl.vtx_buffer.data_address(), nv * vsize))
            idx = np.frombuffer(ctypes.string_at(dl.idx_buffer.data_address(), ni * isize), idx_dtype)
            iparts.append(idx.astype(np.uint32) + np.uint32(nv_total))
            starts.append(ni_total)
            nv_total += nv
            ni_total += ni
        blend_off = False
        try:
            if lists:
                self._upload(self._vbo, b"".join(vparts))
                self._upload(self._ibo, np.concatenate(iparts).tobytes())
            for dl, first in zip(lists, starts):
                for cmd in dl.cmd_buffer:
                    if cmd.elem_count == 0:
                        continue
                    cx0 = (cmd.clip_rect.x - ox) * sx
                    cy0 = (cmd.clip_rect.y - oy) * sy
                    cx1 = (cmd.clip_rect.z - ox) * sx
                    cy1 = (cmd.clip_rect.w - oy) * sy
                    cx0, cy0 = max(cx0, 0.0), max(cy0, 0.0)
                    cx1, cy1 = min(cx1, fb_w), min(cy1, fb_h)
                    if cx1 <= cx0 or cy1 <= cy0:
                        continue
                    tid = cmd.tex_ref.get_tex_id()
                    tex = self._lookup(tid)
                    if tex is None:
                        continue
                    tex.use(0)
                    opaque = tid in self._opaque
                    if opaque != blend_off:
                        (ctx.disable if opaque else ctx.enable)(moderngl.BLEND)
                        blend_off = opaque
                    ctx.scissor = (int(cx0), int(fb_h - cy1), int(cx1 - cx0), int(cy1 - cy0))
                    self._vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=first + cmd.idx_offset)
                    self.draw_calls += 1
        finally:
            ctx.scissor = None
            ctx.disable(moderngl.BLEND)

    def _lookup(self, tex_id: int):
        return self._textures.get(tex_id) or self._user.get(tex_id)

    @staticmethod
    def _upload(buf: moderngl.Buffer, data: bytes) -> None:
        # Orphan first: fresh storage, so the write never waits for last frame's draws.
        # (Same GL name: the VAO stays valid.)
        buf.orphan(max(len(data), buf.size if buf.size >= len(data) else 2 * len(data)))
        buf.write(data)

    # ------------------------------------------------------------- cleanup
    def release(self) -> None:
        """Release the GL objects (call with the imgui context still current)."""
        if imgui.get_current_context():
            for tex in imgui.get_platform_io().textures:
                if tex.tex_id in self._textures:
                    tex.set_tex_id(0)
                    tex.status = imgui.ImTextureStatus.destroyed
        for t in self._textures.values():
            t.release()
        self._textures.clear()
        self._user.clear()
        for o in (self._vao, self._vbo, self._ibo, self.prog):
            o.release()
