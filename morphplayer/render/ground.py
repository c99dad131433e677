"""Sky and ground: the sky gradient and the ground plane (a grid with soft
blob shadows under the figures).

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

The ground of the split is drawn as a mesh on the plane (:func:`ground_mesh`,
shaders/ground_mesh_vert.glsl): rings around the camera target's ground
point carry the fog per vertex (it depends on the distance from that point
alone), so the fragment shader computes only the grid, and past the fog's
end (the horizon colour) a second program writes one colour.  The fog's
error, piecewise linear between rings, is under 1/255 of the colour
(tests/render/test_ground_split.py); the 3D view's ground pass costs ~20%
less CPU on llvmpipe (BENCHMARKS.md, issue 16).  The sky then runs over its
own pixels only (SKY_CLIP in shaders/ground_vert.glsl: the same affine
plane depth tells them apart) instead of over every pixel with the depth
test rejecting the ground's.  ``use_mesh`` / ``clip_sky`` False give the
plane triangle and the full-screen sky, the exact references the tests
compare with.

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
FOG_STEPS = 8        # rings across the fog band (ground_mesh_vert.glsl: the fog's error)
MESH_SEGMENTS = 32   # around each ring


def ground_mesh(steps: int = FOG_STEPS, segments: int = MESH_SEGMENTS):
    """The ground mesh's vertices ``(V, 3)`` f4 (ring index k, cos, sin of
    the angle; see shaders/ground_mesh_vert.glsl) and triangle indices
    ``(T, 3)`` i4: a fan on the disc inside the fog (k 0 to 1), ``2 *
    segments`` triangles per step of the fog band (k 1 to K + 1), then the
    outer band (k K + 1 to K + 2) as the last ``2 * segments`` rows, which
    are drawn with their own program (the fog is 1 there: one colour).
    Rings share vertices, so the mesh has no T-junction (no cracks)."""
    a = 2 * np.pi * np.arange(segments) / segments
    rings = np.arange(1, steps + 3)
    vert = np.concatenate([[[0.0, 1.0, 0.0]],
                           np.c_[np.repeat(rings, segments), np.tile(np.cos(a), len(rings)),
                                 np.tile(np.sin(a), len(rings))]]).astype("f4")
    j = np.arange(segments)
    jn = (j + 1) % segments
    tris = [np.c_[np.zeros(segments, int), 1 + j, 1 + jn]]
    for r in range(len(rings) - 1):
        i0, i1 = 1 + r * segments, 1 + (r + 1) * segments
        tris.append(np.c_[i0 + j, i1 + j, i1 + jn])
        tris.append(np.c_[i0 + j, i1 + jn, i0 + jn])
    return vert, np.concatenate(tris).astype("i4")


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


def untranslated(view_proj: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """``view_proj @ T(eye)`` (4x4): the same rotation and projection seen
    from the origin (the view is ``R T(-eye)``).  Its translation column is
    zero only to rounding, which differs with ``eye``: a caller that knows
    the rotation (the renderer: ``Camera.sky_view_projection``) passes it
    exactly, so that the cached sky's key stays the same as the eye moves."""
    t = np.eye(4)
    t[:3, 3] = np.asarray(eye, np.float64)
    return np.asarray(view_proj, np.float64) @ t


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
        self.mesh_prog = shaders.program(ctx, "ground_mesh_vert", "ground_frag", {"MESH": 1})
        self.band_prog = shaders.program(ctx, "ground_mesh_vert", "ground_frag", {"FAR_BAND": 1})
        self._steps, self._segments = FOG_STEPS, MESH_SEGMENTS
        vert, tris = ground_mesh(self._steps, self._segments)
        self._mesh_vbo = ctx.buffer(vert.tobytes())
        # Two index buffers (inside the fog's end, the outer band), one per program.
        split = len(tris) - 2 * self._segments
        self._mesh_ibos = [ctx.buffer(tris[:split].tobytes()), ctx.buffer(tris[split:].tobytes())]
        self._mesh_vaos = [ctx.vertex_array(p, [(self._mesh_vbo, "3f", "a_ring")], ibo, index_element_size=4)
                           for p, ibo in zip((self.mesh_prog, self.band_prog), self._mesh_ibos)]
        self.use_mesh = True      # False: the plane triangle (GROUND_ONLY), the exact reference
        self._sky_vao = ctx.vertex_array(self.sky_prog, [])
        self.sky_clip_prog = shaders.program(ctx, "ground_vert", "ground_frag", {"SKY_ONLY": 1, "SKY_CLIP": 1})
        self._sky_clip_vao = ctx.vertex_array(self.sky_clip_prog, [])
        self.clip_sky = True      # False: the sky over every pixel, the depth test leaving the ground
        # sky_cache: the sky and the ground past the fog's end as an image
        # kept between frames (see _sky_image), copied into the view instead
        # of the clear, the sky pass and the band pass.
        self.sky_cache = True
        self._sky_tex = self._sky_fbo = self._sky_depth = None
        self._band_all_vao = self._band_all_ibo = None   # the band's program from one ring inside
        self._sky_key = None
        self._sky_pending = None  # a key seen once: drawn if the next frame has it too
        self.sky_redraws = 0      # times the cached sky was drawn (tests count them)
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
             near: float = 0.1, far: float = 100.0, fbo: moderngl.Framebuffer | None = None,
             sky_view_proj: np.ndarray | None = None, sky_center: np.ndarray | None = None) -> None:
        """Sky and (if ``show_ground``) the ground at ``center``'s height;
        ``near``/``far``: the projection's clip planes (for the ground's depth).

        ``fbo``: the bound framebuffer, which this then clears itself (colour
        and depth), or, where the cached background applies
        (:attr:`sky_cache`), fills from it (colour and depth: the sky and the
        ground past the fog's end, see :meth:`_sky_image`); None: the caller
        cleared it.  ``sky_view_proj``: ``view_proj`` seen from the origin
        (rotation and projection only; see :func:`untranslated`), None:
        computed from ``view_proj`` and ``eye``; ``sky_center``: ``center -
        eye`` likewise (the ground mesh's centre seen from the origin)."""
        a, b = (far + near) / (near - far), 2 * far * near / (near - far)
        inv_vp = np.linalg.inv(view_proj)
        inv = np.ascontiguousarray(inv_vp.T, "f4").tobytes()
        # The sky's rays from the eye: view_proj with the eye's translation
        # undone (P R T(-eye) T(eye) = P R), so the sky does not depend on
        # where the eye is, only on the rotation, projection and size: what
        # lets a camera that follows a walking figure reuse it.
        if sky_view_proj is None:
            sky_view_proj = untranslated(view_proj, eye)
        sky_inv = np.ascontiguousarray(np.linalg.inv(sky_view_proj).T, "f4").tobytes()
        vals = {"u_eye": tuple(float(c) for c in eye), "u_center": tuple(float(c) for c in center),
                "u_spacing": float(spacing), "u_shadow_rect": rect, "u_color": colors["ground"],
                "u_line_color": colors["grid"], "u_horizon": colors["horizon"],
                "u_zenith": colors["zenith"], "u_fog": (0.45 * extent, 0.95 * extent),
                "u_show_ground": bool(show_ground), "u_shadow": 0, "u_depth": (-a, b / far)}
        ctx = self.ctx
        plane = plane_depth(view_proj, float(center[1]), eye) if show_ground else None
        sky_done = False
        if fbo is not None:
            # Single-sample targets only: into a multisample one the copy
            # is a resolve-like blit, and a GPU gains nothing from this.
            if self.sky_cache and fbo.samples == 0 and (plane is not None or not show_ground):
                band = plane is not None and self.use_mesh
                sky_done = self._sky_image(fbo, sky_inv, vals, sky_view_proj if band else None,
                                           np.asarray(center, np.float64) - np.asarray(eye, np.float64)
                                           if sky_center is None else sky_center)
            if not sky_done:
                fbo.clear(*colors["horizon"], 1.0, depth=1.0)
        self.shadow_tex.use(0)
        if plane is None and show_ground:     # the single pass: sky and ground, depth per pixel
            passes = [(self.prog, self.vao, "1")]
        elif plane is None:                   # no ground: the sky everywhere
            passes = [] if sky_done else [(self.sky_prog, self._sky_vao, "<=")]
        else:                                 # the ground, then the sky where it left depth 1
            vals["u_plane"] = plane
            if self.use_mesh:
                # With the cached background the band past the fog's end is in it.
                self._draw_mesh(view_proj, inv_vp, center, vals,
                                self._mesh_vaos[:1] if sky_done else self._mesh_vaos)
                passes = []
            else:
                passes = [(self.ground_prog, self._ground_vao, "1")]
            if sky_done:
                pass                          # the cached sky is already under the ground
            elif self.clip_sky:
                # 1 - k (z - 1) >= 0 at the screen's corners, where z is largest.
                zmax = plane[2] + abs(plane[0]) + abs(plane[1])
                vals["u_sky_clip"] = 1.0 / max(zmax - 1.0, 1.0)
                passes.append((self.sky_clip_prog, self._sky_clip_vao, "<="))
            else:
                passes.append((self.sky_prog, self._sky_vao, "<="))
        for p, vao, func in passes:
            sky = p is self.sky_prog or p is self.sky_clip_prog
            p["u_inv_view_proj"].write(sky_inv if sky else inv)
            for k, v in vals.items():
                if k in p and v is not None:
                    p[k].value = v
            if sky:
                p["u_eye"].value = (0.0, 0.0, 0.0)   # the rays of sky_inv start at the origin
            ctx.depth_func = func     # "1" (always): the single pass lays down the depth itself
            # The clipped sky leaves the cleared depth (1) as the full-screen sky did.
            ctx.fbo.depth_mask = p is not self.sky_clip_prog
            vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.fbo.depth_mask = True
        ctx.depth_func = "<"
        if show_ground and self.footprint is not None:
            self._draw_shadow(view_proj, center, rect, colors["horizon"], vals["u_fog"])

    def _sky_image(self, fbo, sky_inv: bytes, vals: dict, sky_view_proj=None, sky_center=None) -> bool:
        """Fill ``fbo`` with the background, colour and depth: the sky, and
        (``sky_view_proj`` given) the ground past the fog's end, one colour,
        with its depth.  Both are drawn into an image of ``fbo``'s size,
        redrawn only when what they depend on changes, then copied each
        frame (one blit, colour and depth).

        Neither depends on where the eye is, only on the rotation, the
        projection, the size, the colours and (the band) the fog's radii and
        the eye's offset from the ground point under the camera target
        (``sky_center = center - eye``): a camera that follows a walking
        figure keeps them.  They are drawn as seen from the origin
        (``sky_view_proj``, ``sky_center``); the sky's pixels are then those
        of the full-screen sky pass byte for byte (the same program and
        uniforms), the band's colour is the band pass's (``u_horizon``) and
        its depth the plane's to rounding.  The band is drawn from one ring
        inside the fog's end: the inner mesh, drawn each frame, covers that
        ring again, and near fog 1 its colour is the band's, so a pixel its
        edge leaves (rounding apart from the cached band's) shows the right
        colour (tests/render/test_sky_cache.py).

        Returns False (``fbo`` untouched: the caller draws the passes) for
        a key seen for the first time: the image is drawn on the second
        frame in a row with that key, so an orbiting camera, whose key
        changes every frame, pays nothing for it.  On llvmpipe the blit is
        a memcpy (~0.1 ms) against the clear, the sky pass and the band (~1-2 ms of
        CPU at 643x560, BENCHMARKS.md issue 16)."""
        ctx = self.ctx
        size = tuple(fbo.size)
        band = None
        if sky_view_proj is not None:
            band = (np.asarray(sky_center, np.float64).astype("f4").tobytes(), vals["u_fog"])
        key = (size, sky_inv, vals["u_horizon"], vals["u_zenith"], band)
        if self._sky_key != key:
            if self._sky_pending != key:
                self._sky_pending = key
                return False
            if self._sky_tex is None or self._sky_tex.size != size:
                if self._sky_tex is not None:
                    self._sky_fbo.release()
                    self._sky_tex.release()
                    self._sky_depth.release()
                self._sky_tex = ctx.texture(size, 4)
                self._sky_depth = ctx.depth_renderbuffer(size)   # the view's depth format: a memcpy
                self._sky_fbo = ctx.framebuffer([self._sky_tex], self._sky_depth)
            self._sky_fbo.use()
            ctx.viewport = (0, 0) + size
            self._sky_fbo.clear(depth=1.0)
            p = self.sky_prog
            p["u_inv_view_proj"].write(sky_inv)
            for k in ("u_horizon", "u_zenith"):
                if k in p:
                    p[k].value = vals[k]
            if "u_eye" in p:
                p["u_eye"].value = (0.0, 0.0, 0.0)
            ctx.disable(moderngl.DEPTH_TEST)
            self._sky_vao.render(moderngl.TRIANGLES, vertices=3)
            ctx.enable(moderngl.DEPTH_TEST)
            if band is not None:
                if self._band_all_vao is None:
                    vert, tris = ground_mesh(self._steps, self._segments)
                    # The last step of the fog band and the outer band.
                    self._band_all_ibo = ctx.buffer(tris[-4 * self._segments:].tobytes())
                    self._band_all_vao = ctx.vertex_array(self.band_prog, [(self._mesh_vbo, "3f", "a_ring")],
                                                          self._band_all_ibo, index_element_size=4)
                svp = np.asarray(sky_view_proj, np.float64)
                self._draw_mesh(svp, np.linalg.inv(svp), np.asarray(sky_center, np.float64), vals,
                                [self._band_all_vao])
            self._sky_key = key
            self.sky_redraws += 1
        ctx.copy_framebuffer(fbo, self._sky_fbo)     # colour and depth
        fbo.use()
        ctx.viewport = (0, 0) + size
        return True

    def _draw_mesh(self, view_proj, inv_vp, center, vals, vaos) -> None:
        """The ground mesh (:func:`ground_mesh`): the grid with the fog per
        vertex inside the fog's end, one colour beyond; its outer ring holds
        every point of the view frustum (its 8 corners, the polygon's inner
        radius), so the clipper, not the mesh, bounds the ground as before."""
        ctx = self.ctx
        corners = np.array([[x, y, z, 1.0] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) @ inv_vp.T
        corners = corners[:, :3] / corners[:, 3:]
        reach = float(np.hypot(corners[:, 0] - center[0], corners[:, 2] - center[2]).max())
        f0, f1 = vals["u_fog"]
        outer = max(reach, f1) * 1.01 / np.cos(np.pi / self._segments)
        vp = np.ascontiguousarray(np.asarray(view_proj).T, "f4").tobytes()
        uni = dict(vals, u_center=tuple(float(c) for c in center),
                   u_rings=(float(f0), float(f1), float(outer), float(self._steps)))
        ctx.depth_func = "1"      # nothing is drawn before the ground
        for vao in vaos:
            p = vao.program
            p["u_view_proj"].write(vp)
            for k, v in uni.items():
                if k in p and v is not None:
                    p[k].value = v
            vao.render(moderngl.TRIANGLES)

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
        for o in (self._sky_fbo, self._sky_tex, self._sky_depth, self._band_all_vao, self._band_all_ibo,
                  self._sky_clip_vao, self.sky_clip_prog, *self._mesh_vaos, self._mesh_vbo, *self._mesh_ibos, self.mesh_prog, self.band_prog, self.vao, self._ground_vao, self._sky_vao, self.ground_prog, self.sky_prog, self._overlay_vao, self.overlay_prog, self._shadow_vao, self._blobs, self._quad, self.shadow_fbo,
                  self.shadow_tex, self.prog, self.shadow_prog):
            if o is not None:
                o.release()
