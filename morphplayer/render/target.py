"""Offscreen render targets: draw into ``fbo``, then :meth:`resolve` into a
single-sample image that can be read back or shown.

Antialiasing (``aa``):
- ``"msaa"``: ``samples``-times multisampling (clamped to the context's
  maximum), resolved by a full-screen shader pass over a multisample texture
  rather than ``glBlitFramebuffer``: the same mean of the samples, but on
  llvmpipe 0.5 ms instead of 2.6 ms at 640x360;
- ``"fxaa"``: one sample per pixel, then an FXAA pass (~1 ms at 640x360 on
  llvmpipe).  Software rasterisers shade every sample, so 4x MSAA costs them
  about as much as 4x supersampling: FXAA is what keeps capture at 60 fps;
- ``"none"``; ``"auto"``: MSAA on a GPU, FXAA on a software rasteriser.
"""
from __future__ import annotations

import moderngl

from . import shaders
from ..errors import InputError

MAX_SIZE = 16384  # refused beyond this even if a driver claims more
AA_MODES = ("auto", "msaa", "fxaa", "none")
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader", "software")


def is_software(ctx: moderngl.Context) -> bool:
    return any(s in ctx.info.get("GL_RENDERER", "").lower() for s in SOFTWARE_RENDERERS)


def check_size(width: int, height: int, ctx: moderngl.Context | None = None, what="--size") -> None:
    """Refuse sizes of 0, negatives and anything the GL cannot allocate."""
    limit = MAX_SIZE
    if ctx is not None:
        limit = min(limit, int(ctx.info.get("GL_MAX_RENDERBUFFER_SIZE", MAX_SIZE)),
                    int(ctx.info.get("GL_MAX_TEXTURE_SIZE", MAX_SIZE)))
    if not (1 <= width <= limit and 1 <= height <= limit):
        raise InputError(what, f"image size {width}x{height} is outside 1x1 .. {limit}x{limit}")


class RenderTarget:
    """Colour (RGBA8) + depth to draw into, and the resolved image.

    ``fbo`` is what the renderer draws into; after :meth:`resolve`,
    ``resolved`` (backed by ``texture``) holds the final image.
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], samples: int = 4, aa: str = "msaa"):
        check_size(*size, ctx=ctx)
        if aa not in AA_MODES:
            raise ValueError(f"aa must be one of {AA_MODES}, not {aa!r}")
        if aa == "auto":
            aa = "fxaa" if is_software(ctx) else "msaa"
        samples = max(0, min(int(samples), int(ctx.max_samples)))
        if aa == "msaa" and samples <= 1:
            aa = "none"
        self.ctx = ctx
        self.aa = aa
        self.aa_region = None  # FXAA only inside (x, y, w, h); None: everywhere (see resolve)
        self.size = (int(size[0]), int(size[1]))
        self.samples = samples if aa == "msaa" else 0
        self.texture = ctx.texture(self.size, 4)
        self.resolved = ctx.framebuffer(color_attachments=[self.texture])
        self._prog = self._vao = self._color = None
        if aa == "msaa":
            self._color = ctx.texture(self.size, 4, samples=self.samples)
            self._depth = ctx.depth_renderbuffer(self.size, samples=self.samples)
            self._prog = shaders.program(ctx, "resolve_vert", "resolve_frag")
            self._prog["u_samples"].value = self.samples
        elif aa == "fxaa":
            self._color = ctx.texture(self.size, 4)
            self._color.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._color.repeat_x = self._color.repeat_y = False
            self._depth = ctx.depth_renderbuffer(self.size)
            self._prog = shaders.program(ctx, "resolve_vert", "fxaa_frag")
            self._prog["u_texel"].value = (1.0 / self.size[0], 1.0 / self.size[1])
        else:
            self._depth = ctx.depth_renderbuffer(self.size)
        if self._prog is not None:
            self._prog["u_image"].value = 0
            self._vao = ctx.vertex_array(self._prog, [])
            self.fbo = ctx.framebuffer([self._color], self._depth)
        else:
            self.fbo = ctx.framebuffer([self.texture], self._depth)

    @property
    def aspect(self) -> float:
        return self.size[0] / self.size[1]

    def resolve(self) -> moderngl.Framebuffer:
        """Resolve the drawn image (MSAA mean or FXAA); returns the framebuffer to read.

        FXAA with :attr:`aa_region` set (by the renderer: the pixels the figures
        may cover, ``(x, y, w, h)`` from the bottom left) copies the image and
        runs the pass only there: FXAA changes no pixel away from a figure
        (the sky and ground are left alone), and on llvmpipe the pass costs the
        same for every pixel it covers (its early exit is masked, not skipped),
        ~20 ms of CPU for a 640x560 view against ~0.1 ms for the copy.  The
        alpha outside the region is then the drawn one (0 on sky and ground),
        which nothing reads (the view is drawn opaque, captures drop alpha)."""
        if self._prog is not None:
            ctx = self.ctx
            region = self.aa_region if self.aa == "fxaa" else None
            if region is not None:
                ctx.copy_framebuffer(self.resolved, self.fbo)
                if region[2] <= 0 or region[3] <= 0:
                    return self.resolved
            self.resolved.use()
            ctx.viewport = (0, 0) + self.size
            ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
            self._color.use(0)
            ctx.scissor = region
            try:
                self._vao.render(moderngl.TRIANGLES, vertices=3)
            finally:
                ctx.scissor = None
        return self.resolved

    def release(self) -> None:
        for o in (self._vao, self._prog, self.fbo, self.resolved, self._color, self._depth, self.texture):
            if o is not None:
                o.release()
