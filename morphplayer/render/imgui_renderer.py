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

With a background colour (:meth:`ImguiRenderer.render`, as the App draws)
the UI is kept in a layer between frames and only the rectangles whose
draw lists changed are redrawn (:mod:`.imgui_damage`); the layer is then
copied into the framebuffer.

Texture ids given to imgui are the GL names (``texture.glo``), unique per
context.  Its GLSL is ``shaders/imgui_vert.glsl`` and ``imgui_frag.glsl``.
Nothing here is cached at module level.
"""
from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

from . import imgui_damage, shaders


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
        self._static: set = set()                          # user textures whose pixels never change
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        pio = imgui.get_platform_io()
        size = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 4096))
        pio.renderer_texture_max_width = size
        pio.renderer_texture_max_height = size
        self.draw_calls = 0  # of the last render(), for tests and benchmarks
        # render(background=...): redraw only what changed, in a layer kept between frames.
        self.cache = True
        self.damaged = None   # the last render's redrawn rectangles (None: all), for tests
        self._damage = imgui_damage.Damage()
        self._layer = self._layer_tex = None
        self._pbo = None                                    # image copies into the layer
        self._user_fbos: dict[int, moderngl.Framebuffer] = {}   # user texture -> framebuffer to read it
        self._idx_dtype = np.uint16 if imgui.INDEX_SIZE == 2 else np.uint32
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
    def register_texture(self, texture: moderngl.Texture, opaque: bool = False,
                         static: bool = False) -> imgui.ImTextureRef:
        """Make a moderngl texture drawable with ``imgui.image``; returns its ref.

        opaque: the image has no transparency (the 3D view): its draws skip
        blending, which halves their cost on a software rasteriser.
        static: its pixels do not change while it is registered (a new image
        is a new texture, registered again): a frame that draws it where the
        last one did need not redraw it (see :meth:`render`); otherwise
        (the 3D view) its draws are redrawn every frame."""
        self._user[texture.glo] = texture
        (self._opaque.add if opaque else self._opaque.discard)(texture.glo)
        (self._static.add if static else self._static.discard)(texture.glo)
        self._damage.reset()   # a GL name may come back for another image
        return imgui.ImTextureRef(texture.glo)

    def unregister_texture(self, texture: moderngl.Texture) -> None:
        fbo = self._user_fbos.pop(texture.glo, None)
        if fbo is not None:
            fbo.release()
        self._user.pop(texture.glo, None)
        self._opaque.discard(texture.glo)
        self._static.discard(texture.glo)
        self._damage.reset()

    def _update_textures(self) -> bool:
        """Create / update / destroy what imgui asks for; whether anything changed."""
        changed = False
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.ok:
                self._update_texture(tex)
                changed = True
        return changed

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
    def render(self, draw_data, framebuffer: moderngl.Framebuffer, background=None) -> None:
        """Draw ``draw_data`` (from ``imgui.get_draw_data()``) into ``framebuffer``.
        Leaves blending and scissoring off.

        background: None: drawn over what ``framebuffer`` holds.  An RGBA
        colour: the UI is the framebuffer's whole picture on that colour;
        with :attr:`cache` on (the default) it is kept in a layer of the
        renderer's own, only the rectangles whose draws changed since the
        last frame are redrawn there (:mod:`.imgui_damage`: the same pixels,
        about a quarter of the CPU while a clip plays) and the layer is copied into
        ``framebuffer`` (a window's back buffer holds nothing after a swap)."""
        fonts_changed = self._update_textures()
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
        lists, starts = self._snapshot(draw_data)
        view = imgui_damage.View((ox, oy), (sx, sy), (fb_w, fb_h))
        ctx = self.ctx
        try:
            if background is None or not self.cache:
                self._upload_lists(lists)
                framebuffer.use()
                ctx.viewport = (0, 0, fb_w, fb_h)
                self._draw(lists, starts, view, None, background)
                self.damaged = None
                return
            layer = self._ensure_layer((fb_w, fb_h))
            if fonts_changed:
                self._damage.reset()
            rects = self._damage.update(lists, view, self._idx_dtype, tuple(float(c) for c in background))
            self.damaged = rects
            layer.use()
            ctx.viewport = (0, 0, fb_w, fb_h)
            if rects is None or rects:
                self._upload_lists(lists)
            for rect in [None] if rects is None else rects:
                self._draw(lists, starts, view, rect, background, self._layer_tex)
            ctx.scissor = None
            ctx.disable(moderngl.BLEND)
            ctx.copy_framebuffer(framebuffer, layer)
            framebuffer.use()
        finally:
            ctx.scissor = None
            ctx.disable(moderngl.BLEND)

    def _snapshot(self, draw_data):
        """The frame's non-empty draw lists as :class:`~.imgui_damage.DrawList`
        (bytes copied out of imgui) and where each one's indices start in the
        shared index buffer."""
        vsize, isize = imgui.VERTEX_SIZE, imgui.INDEX_SIZE
        user, static = self._user, self._static
        lists, starts = [], []
        ni_total = 0
        for dl in draw_data.cmd_lists:
            ni = dl.idx_buffer.size()
            if ni == 0:
                continue
            nv = dl.vtx_buffer.size()
            cmds, users = [], []
            for cmd in dl.cmd_buffer:
                c = cmd.clip_rect
                tid = cmd.tex_ref.get_tex_id()
                cmds.append((c.x, c.y, c.z, c.w, cmd.elem_count, cmd.idx_offset, tid))
                users.append(tid in user and tid not in static)
            lists.append(imgui_damage.DrawList(
                ctypes.string_at(dl.vtx_buffer.data_address(), nv * vsize),
                ctypes.string_at(dl.idx_buffer.data_address(), ni * isize), tuple(cmds), tuple(users)))
            starts.append(ni_total)
            ni_total += ni
        return lists, starts

    def _upload_lists(self, lists) -> None:
        # One upload per frame for all draw lists: writing a buffer that queued
        # draws still read makes a software rasteriser (llvmpipe) finish them
        # first, so a write per list would flush the frame a dozen times.
        if not lists:
            return
        iparts, nv_total = [], 0
        for dl in lists:
            idx = np.frombuffer(dl.idx, self._idx_dtype)
            iparts.append(idx.astype(np.uint32) + np.uint32(nv_total))
            nv_total += len(dl.vtx) // imgui.VERTEX_SIZE
        self._upload(self._vbo, b"".join(dl.vtx for dl in lists))
        self._upload(self._ibo, np.concatenate(iparts).tobytes())

    def _draw(self, lists, starts, view, rect, background, layer_tex=None) -> None:
        """Clear to ``background`` and draw every command of ``lists``
        (uploaded) into the bound framebuffer, each scissored to its clip
        rectangle and, where ``rect`` is given (a damaged rectangle,
        top-left pixels), to that too: the same integer boxes either way, so
        a pixel gets the same draws redrawn or not.

        What an opaque image quad covers wholly (the 3D view) hides what is
        under it: the clear and the draws before it are skipped there.
        ``layer_tex``: the bound framebuffer's texture; an opaque image shown
        1:1 (nearest sampling, upright) is then copied into it through a
        pixel buffer instead of drawn (the same texels: a memory copy on a
        software rasteriser, ~0.3 against ~2 ms for the 3D view)."""
        ctx = self.ctx
        fb_w, fb_h = view.size
        (ox, oy), (sx, sy) = view.origin, view.scale
        # GL x0, y0, x1, y1 (bottom-left origin) that every scissor box stays in.
        bound = (0, 0, fb_w, fb_h) if rect is None else (rect[0], fb_h - rect[3], rect[2], fb_h - rect[1])
        todo = []   # (list, its first index, cmd number, GL scissor box x0 y0 x1 y1)
        for dl, first in zip(lists, starts):
            if rect is not None and imgui_damage.intersect(dl.rect(view), rect) is None:
                continue
            for k, (cx0, cy0, cx1, cy1, count, _, _) in enumerate(dl.cmds):
                if count == 0:
                    continue
                cx0, cy0 = max((cx0 - ox) * sx, 0.0), max((cy0 - oy) * sy, 0.0)
                cx1, cy1 = min((cx1 - ox) * sx, fb_w), min((cy1 - oy) * sy, fb_h)
                if cx1 <= cx0 or cy1 <= cy0:
                    continue
                # The GL scissor box (bottom-left origin) of the clip rectangle ...
                x0, y0 = int(cx0), int(fb_h - cy1)
                x1, y1 = x0 + int(cx1 - cx0), y0 + int(cy1 - cy0)
                # ... within the damaged rectangle.
                x0, y0 = max(x0, bound[0]), max(y0, bound[1])
                x1, y1 = min(x1, bound[2]), min(y1, bound[3])
                if x1 > x0 and y1 > y0:
                    todo.append((dl, first, k, (x0, y0, x1, y1)))
        quads = {}
        for n in range(len(todo) - 1, -1, -1):     # the last opaque image over all of it
            dl, _, k, box = todo[n]
            if dl.cmds[k][6] not in self._opaque or box != bound:
                continue
            q = quads[n] = dl.image_quad(k, view, self._idx_dtype)
            if q is not None and _covers((q[0][0], fb_h - q[0][3], q[0][2], fb_h - q[0][1]), bound):
                todo = todo[n:]
                quads = {0: q}
                break
        else:
            if background is not None:
                ctx.scissor = None if rect is None else _gl_box(rect, fb_h)
                ctx.clear(*background)
            quads = {}
        ctx.enable_only(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA,
                          moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        blend_off = False
        for n, (dl, first, k, (x0, y0, x1, y1)) in enumerate(todo):
            _, _, _, _, count, offset, tid = dl.cmds[k]
            tex = self._lookup(tid)
            if tex is None:
                continue
            opaque = tid in self._opaque
            if opaque and layer_tex is not None:
                q = quads[n] if n in quads else dl.image_quad(k, view, self._idx_dtype)
                if q is not None and self._copy_image(tex, q, (x0, y0, x1, y1), fb_h, layer_tex):
                    self.draw_calls += 1
                    continue
            tex.use(0)
            if opaque != blend_off:
                (ctx.disable if opaque else ctx.enable)(moderngl.BLEND)
                blend_off = opaque
            ctx.scissor = (x0, y0, x1 - x0, y1 - y0)
            self._vao.render(moderngl.TRIANGLES, vertices=count, first=first + offset)
            self.draw_calls += 1

    def _copy_image(self, tex, quad, box, fb_h, layer_tex) -> bool:
        """Copy the part of ``tex`` that ``quad`` (see
        :meth:`~.imgui_damage.DrawList.image_quad`) shows inside the GL box
        ``box`` into ``layer_tex``, if the quad shows it texel for pixel,
        upright, with nearest sampling; whether it did."""
        (qx0, qy0, qx1, qy1), uv = quad
        if uv != (0.0, 1.0, 1.0, 0.0) or (qx1 - qx0, qy1 - qy0) != tex.size \
                or tex.filter != (moderngl.NEAREST, moderngl.NEAREST) or tex.components != 4 or tex.dtype != "f1":
            return False
        gx, gy = qx0, fb_h - qy1               # the texture's (0, 0) in the layer, GL pixels
        x0, y0 = max(box[0], gx), max(box[1], gy)
        x1, y1 = min(box[2], qx1), min(box[3], gy + tex.size[1])
        if x1 <= x0 or y1 <= y0:
            return True
        w, h = x1 - x0, y1 - y0
        if self._pbo is None or self._pbo.size < 4 * w * h:
            if self._pbo is not None:
                self._pbo.release()
            self._pbo = self.ctx.buffer(reserve=4 * w * h)
        fbo = self._user_fbos.get(tex.glo)
        if fbo is None:
            fbo = self._user_fbos[tex.glo] = self.ctx.framebuffer([tex])
        fbo.read_into(self._pbo, viewport=(x0 - gx, y0 - gy, w, h), components=4, alignment=1)
        layer_tex.write(self._pbo, viewport=(x0, y0, w, h), alignment=1)
        return True

    def _ensure_layer(self, size):
        if self._layer is None or self._layer.size != size:
            self._release_layer()
            self._layer_tex = self.ctx.texture(size, 4)
            self._layer = self.ctx.framebuffer([self._layer_tex])
            self._damage.reset()
        return self._layer

    def _release_layer(self) -> None:
        if self._layer is not None:
            self._layer.release()
            self._layer_tex.release()
        self._layer = self._layer_tex = None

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
        for fbo in self._user_fbos.values():
            fbo.release()
        self._user_fbos.clear()
        self._release_layer()
        if self._pbo is not None:
            self._pbo.release()
            self._pbo = None
        for o in (self._vao, self._vbo, self._ibo, self.prog):
            o.release()


def _gl_box(rect, fb_h: int) -> tuple:
    """Top-left pixel rectangle ``(x0, y0, x1, y1)`` -> GL scissor ``(x, y, w, h)``."""
    return (rect[0], fb_h - rect[3], rect[2] - rect[0], rect[3] - rect[1])


def _covers(a, b) -> bool:
    """Whether box ``a`` (x0, y0, x1, y1) contains box ``b``."""
    return a[0] <= b[0] and a[1] <= b[1] and a[2] >= b[2] and a[3] >= b[3]
