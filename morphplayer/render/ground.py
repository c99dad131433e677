"""Sky and ground: one full-screen pass drawing the sky gradient and the
ground plane (a grid with soft blob shadows under the figures).

The sky and ground are two passes over one full-screen triangle each
(:func:`plane_depth`): the ground's triangle lies on the ground plane, so the
clipper keeps only ground pixels and the rasteriser gives them the plane's
depth (no ``gl_FragDepth``, which on llvmpipe costs the early depth test);
the sky then fills what the ground left, rejected by the depth test before
its shader elsewhere.  Each pixel runs one side of what was a branch, and
no pixel writes ``gl_FragDepth``: 14-15% less CPU for the pass in the
1280x720 player on llvmpipe (BENCHMARKS.md, issue 16).  Where the split
cannot give the same pixels (eye at or below the ground, ground nearer than
the near plane) the single pass of before is drawn.

Shadows are blobs rather than a shadow map: one soft disc per joint and per
bone midpoint, splatted top-down with MAX blending into a small R8 texture
around the figures, which a second pass lays over the drawn ground: a quad
on the ground plane covering only the blobs' footprint (sampling it in the
full-screen pass cost every pixel of the view the lookup).  It is cheap (a few
hundred quads into 256x256 even for 100 characters), needs no second pass of
the skinned meshes, and puts contact shadows exactly under the feet, which
is what shows that a foot is planted.
"""
from __future__ import annotations

import math

import numpy as np
import moderngl

from . import shaders

SHADOW_RES = 256


def nice_spacing(scale: float) -> float:
    """A round grid spacing (1, 2 or 5 times a power of ten) near ``scale / 4``."""
    target = max(scale, 1e-9) / 4.0
    e = math.floor(math.log10(target))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10 ** e >= target * 0.7:
            return m * 10 ** e
    return 10.0 ** (e + 1)


def blobs_for(points: np.ndarray, parents: np.ndarray | None, ground: float, scale: float,
              weights: np.ndarray | None = None) -> np.ndarray:
    """Shadow blobs ``(B, 4)`` (x, z, radius, strength) for joint positions
    ``(N, J, 3)``; bone midpoints are added where ``parents`` is given;
    ``weights (N,)`` scale each instance's blobs (a dissolving figure's
    shadow fades with it).  A blob grows and fades with the point's height
    above the ground."""
    pts = np.asarray(points, np.float64).reshape(-1, np.shape(points)[-2], 3)
    if parents is not None and len(parents) > 1:
        par = np.asarray(parents)
        mids = 0.5 * (pts[:, 1:] + pts[:, par[1:]])
        pts = np.concatenate([pts, mids], 1)
    n_per = pts.shape[1]
    p = pts.reshape(-1, 3)
    h = np.maximum(p[:, 1] - ground, 0.0)
    reach = 0.6 * scale
    strength = np.clip(1.0 - h / reach, 0.0, 1.0) ** 1.5 * 0.9
    if weights is not None:
        strength = strength * np.repeat(np.broadcast_to(np.asarray(weights, np.float64), (pts.shape[0],)), n_per)
    radius = 0.07 * scale + 0.3 * h
    b = np.stack([p[:, 0], p[:, 2], radius, strength], 1)
    return b[strength > 1e-3].astype("f4")


def shadow_footprint(blobs: np.ndarray, rect: tuple):
    """World ``(x0, z0, x1, z1)`` holding every blob ``(B, 4)`` disc (x, z,
    radius, strength) that the shadow texture over ``rect`` (x0, z0,
    1/width, 1/depth) keeps, one texel wider on each side (bilinear
    lookups reach half a texel out); None where nothing is left."""
    b = np.asarray(blobs, np.float64).reshape(-1, 4)
    if len(b) == 0:
        return None
    tw, td = 1.0 / rect[2] / SHADOW_RES, 1.0 / rect[3] / SHADOW_RES
    x0 = max(float((b[:, 0] - b[:, 2]).min()) - tw, rect[0])
    z0 = max(float((b[:, 1] - b[:, 2]).min()) - td, rect[1])
    x1 = min(float((b[:, 0] + b[:, 2]).max()) + tw, rect[0] + 1.0 / rect[2])
    z1 = min(float((b[:, 1] + b[:, 2]).max()) + td, rect[1] + 1.0 / rect[3])
    if x1 <= x0 or z1 <= z0:
        return None
    return (x0, z0, x1, z1)


def plane_depth(view_proj: np.ndarray, height: float, eye: np.ndarray) -> tuple | None:
    """``(a, b, c)`` with NDC depth ``z = a x + b y + c`` at NDC ``(x, y)`` on
    the plane ``Y = height`` seen through ``view_proj`` (4x4, column vectors),
    or None where the split passes would differ from the single pass: the
    eye at or below the plane (the single pass shows sky there), the plane
    edge-on, or the plane nearer than the near plane somewhere on screen
    (the clipper would cut it; the single pass clamps its depth to 0).

    The plane ``(0, 1, 0, -height) . X = 0`` in clip space is that row times
    ``inv(view_proj)``; dividing by ``w`` makes it affine in NDC."""
    if float(eye[1]) <= height:
        return None
    pi = np.array([0.0, 1.0, 0.0, -float(height)]) @ np.linalg.inv(np.asarray(view_proj, np.float64))
    if not np.all(np.isfinite(pi)) or abs(pi[2]) < 1e-12 * np.abs(pi).max():
        return None
    a, b, c = -pi[0] / pi[2], -pi[1] / pi[2], -pi[3] / pi[2]
    # Affine: its least value on the screen is at a corner.
    if c - abs(a) - abs(b) < -1.0:
        return None
    return (float(a), float(b), float(c))


class Ground:
    """The grid, its shadow texture and the programs for both."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.prog = shaders.program(ctx, "ground_vert", "ground_frag")
        self.ground_prog = shaders.program(ctx, "ground_vert", "ground_frag", {"PLANE": 1, "GROUND_ONLY": 1})
        self.sky_prog = shaders.program(ctx, "ground_vert", "ground_frag", {"SKY_ONLY": 1})
        self._ground_vao = ctx.vertex_array(self.ground_prog, [])
        self._sky_vao = ctx.vertex_array(self.sky_prog, [])
        self.shadow_prog = shaders.program(ctx, "shadow_vert", "shadow_frag")
        quad = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], "f4")
        self._quad = ctx.buffer(quad.tobytes())   # shadow splat corners
        self.vao = ctx.vertex_array(self.prog, [])
        self.shadow_tex = ctx.texture((SHADOW_RES, SHADOW_RES), 1)
        self.shadow_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.shadow_tex.repeat_x = self.shadow_tex.repeat_y = False
        self.shadow_fbo = ctx.framebuffer([self.shadow_tex])
        self.overlay_prog = shaders.program(ctx, "ground_shadow_vert", "ground_shadow_frag")
        self._overlay_vao = ctx.vertex_array(self.overlay_prog, [])
        self.footprint = None   # (x0, z0, x1, z1) of the last blobs, None: no shadow to lay
        self._blob_cap = 0
        self._blobs = None
        self._shadow_vao = None

    def _ensure_blobs(self, n: int) -> None:
        if n <= self._blob_cap:
            return
        cap = max(256, 1 << (n - 1).bit_length())
        if self._blobs is not None:
            self._shadow_vao.release()
            self._blobs.release()
        self._blobs = self.ctx.buffer(reserve=cap * 16)
        self._shadow_vao = self.ctx.vertex_array(
            self.shadow_prog, [(self._quad, "2f", "a_corner"), (self._blobs, "4f/i", "a_blob")])
        self._blob_cap = cap

    def render_shadows(self, blobs: np.ndarray, rect: tuple) -> None:
        """Splat ``blobs (B, 4)`` into the shadow texture covering ``rect``
        (x0, z0, 1/width, 1/depth)."""
        ctx = self.ctx
        self.shadow_fbo.use()
        self.shadow_fbo.clear(0.0, 0.0, 0.0, 0.0)
        self.footprint = shadow_footprint(blobs, rect)
        if self.footprint is not None:
            self._ensure_blobs(len(blobs))
            self._blobs.write(np.ascontiguousarray(blobs, "f4").tobytes())
            self.shadow_prog["u_rect"].value = rect
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE
            ctx.blend_equation = moderngl.MAX
            self._shadow_vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(blobs))
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.disable(moderngl.BLEND)

    def draw(self, view_proj: np.ndarray, eye: np.ndarray, center: np.ndarray, extent: float,
             spacing: float, rect: tuple, colors: dict, show_ground: bool = True,
             near: float = 0.1, far: float = 100.0) -> None:
        """Sky and (if ``show_ground``) the ground at ``center``'s height;
        ``near``/``far``: the projection's clip planes (for the ground's depth)."""
        a, b = (far + near) / (near - far), 2 * far * near / (near - far)
        inv = np.ascontiguousarray(np.linalg.inv(view_proj).T, "f4").tobytes()
        vals = {"u_eye": tuple(float(c) for c in eye), "u_center": tuple(float(c) for c in center),
                "u_spacing": float(spacing), "u_shadow_rect": rect, "u_color": colors["ground"],
                "u_line_color": colors["grid"], "u_horizon": colors["horizon"],
                "u_zenith": colors["zenith"], "u_fog": (0.45 * extent, 0.95 * extent),
                "u_show_ground": bool(show_ground), "u_shadow": 0, "u_depth": (-a, b / far)}
        ctx = self.ctx
        plane = plane_depth(view_proj, float(center[1]), eye) if show_ground else None
        if plane is None and show_ground:     # the single pass: sky and ground, depth per pixel
            passes = [(self.prog, self.vao, "1")]
        else:                                 # ground (if shown), then sky where it left depth 1
            passes = ([(self.ground_prog, self._ground_vao, "1")] if show_ground else []) \
                + [(self.sky_prog, self._sky_vao, "<=")]
            vals["u_plane"] = plane
        self.shadow_tex.use(0)
        for p, vao, func in passes:
            p["u_inv_view_proj"].write(inv)
            for k, v in vals.items():
                if k in p and v is not None:
                    p[k].value = v
            ctx.depth_func = func     # "1" (always): the single pass lays down the depth itself
            vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        if show_ground and self.footprint is not None:
            self._draw_shadow(view_proj, center, rect, colors["horizon"], vals["u_fog"])

    def _draw_shadow(self, view_proj, center, rect, horizon, fog) -> None:
        """The shadow over the footprint's quad, blended into the ground
        (see shaders/ground_shadow_frag.glsl); depth and alpha untouched."""
        ctx, p = self.ctx, self.overlay_prog
        p["u_view_proj"].write(np.ascontiguousarray(np.asarray(view_proj).T, "f4").tobytes())
        vals = {"u_quad": self.footprint, "u_height": float(center[1]), "u_shadow_rect": rect,
                "u_center": tuple(float(c) for c in center), "u_horizon": horizon, "u_fog": fog, "u_shadow": 0}
        for k, v in vals.items():
            if k in p:
                p[k].value = v
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE
        self._overlay_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)

    def release(self) -> None:
        for o in (self.vao, self._ground_vao, self._sky_vao, self.ground_prog, self.sky_prog, self._overlay_vao, self.overlay_prog, self._shadow_vao, self._blobs, self._quad, self.shadow_fbo,
                  self.shadow_tex, self.prog, self.shadow_prog):
            if o is not None:
                o.release()
