"""The Renderer: one per GL context; owns every GL object it draws with.

    renderer = Renderer(ctx)
    h = renderer.add_character(mesh)                 # uploads geometry once
    renderer.draw(Frame([CharacterDraw(h, skin)]), camera, target)
    renderer.release()

It draws what a :class:`~morphplayer.render.frame.Frame` lists, in this order:
blob shadows, ground grid and sky (two passes, render/ground.py), skinned meshes (dither dissolve) and
surface meta-meshes (:meth:`Renderer.add_meta_mesh`), skeletons.
It computes no animation; it places blob shadows from the posed joints it is
given (``skin @ bind`` for meshes, the positions for skeletons).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import weakref

import numpy as np
import moderngl

from . import shaders
from .camera import Camera
from .frame import Frame
from .frame_key import frame_key
from .ground import Ground, blobs_for, nice_spacing
from .skeleton_draw import SkeletonDrawer
from .skinned_mesh import SkinnedMeshGPU
from .surface_mesh import SurfaceMeshGPU
from .gl_flush import flush
from .target import RenderTarget, is_software


def _set(prog, values: dict) -> None:
    """Set uniforms that the linker kept (unused ones are optimised away)."""
    for k, v in values.items():
        if k in prog:
            prog[k].value = v


def _srgb(c):
    return tuple(float(x) for x in c)


@dataclass
class RenderSettings:
    """Looks that are not part of a frame's content.  Colours are sRGB except
    the lights (linear)."""
    show_meshes: bool = True
    show_skeletons: bool = True
    show_ground: bool = True
    shadows: bool = True
    horizon: tuple = (0.80, 0.84, 0.88)
    zenith: tuple = (0.42, 0.56, 0.74)
    ground: tuple = (0.74, 0.75, 0.74)
    grid: tuple = (0.56, 0.58, 0.60)
    key_color: tuple = (0.95, 0.87, 0.75)
    head_color: tuple = (0.16, 0.17, 0.19)
    sky_light: tuple = (0.17, 0.20, 0.26)
    ground_light: tuple = (0.06, 0.055, 0.05)
    extra: dict = field(default_factory=dict)


def _merge_by_handle(chars: list) -> list:
    """One CharacterDraw per handle: several draws of one character in a frame
    become instances of one draw (they share its joint texture, so drawing
    them one by one would see only the last pose)."""
    groups: dict = {}
    for c in chars:
        groups.setdefault(c.handle.id, []).append(c)
    out = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        if len({bool(c.complement) for c in group}) > 1:
            raise ValueError(f"character {group[0].handle.name!r} is drawn with and without "
                             "complement in one frame; add it twice to the renderer instead")
        skins = [np.asarray(c.skin).reshape((-1,) + np.shape(c.skin)[-3:]) for c in group]
        vis = [np.broadcast_to(np.asarray(c.visibility, np.float32), (len(s),)) for c, s in zip(group, skins)]
        stretch = None
        if any(c.stretch is not None for c in group):
            stretch = np.concatenate([np.broadcast_to(np.eye(4), s.shape) if c.stretch is None else
                                      np.asarray(c.stretch).reshape(s.shape) for c, s in zip(group, skins)])
        morph = None
        if any(c.morph is not None for c in group):    # meta-mesh instances: one weight each
            morph = np.concatenate([np.broadcast_to(np.asarray(0.0 if c.morph is None else c.morph, np.float32),
                                                    (len(s),)) for c, s in zip(group, skins)])
        mw = None
        if any(c.morph_weights is not None for c in group):   # None: that instance's defaults
            mw = [None if c.morph_weights is None else np.asarray(c.morph_weights, np.float64) for c in group]
            T = next(w for w in mw if w is not None).shape[-1]
            mw = np.concatenate([np.broadcast_to(np.nan if w is None else w, (len(s), T))
                                 for w, s in zip(mw, skins)])
        out.append(replace(group[0], skin=np.concatenate(skins), visibility=np.concatenate(vis),
                           stretch=stretch, morph=morph, morph_weights=mw))
    return out


class CharacterHandle:
    """Opaque reference to a character added to a Renderer."""
    __slots__ = ("id", "name")

    def __init__(self, id_: int, name: str):
        self.id, self.name = id_, name

    def __repr__(self) -> str:
        return f"CharacterHandle({self.id}, {self.name!r})"


class Renderer:
    """Draws Frames into framebuffers of its context.

    ctx: a moderngl context (from :mod:`morphplayer.render.context`).
    """

    def __init__(self, ctx: moderngl.Context, settings: RenderSettings | None = None):
        self.ctx = ctx
        self.settings = settings or RenderSettings()
        # (skinning, dissolve) -> program; see shaders/skinned_*.glsl.
        self._skin_progs = {}
        for skinning, defs in (("linear", {}), ("dual_quaternion", {"SKIN_DQ": 1})):
            for dissolve in (False, True):
                d = dict(defs, DISSOLVE=1) if dissolve else defs
                self._skin_progs[skinning, dissolve] = shaders.program(ctx, "skinned_vert", "skinned_frag", d)
        self._feedback_progs = {
            "linear": shaders.program(ctx, "skinned_vert", varyings=("v_world",)),
            "dual_quaternion": shaders.program(ctx, "skinned_vert", defines={"SKIN_DQ": 1},
                                               varyings=("v_world",)),
        }
        # The surface meta-mesh: dissolve -> program, and its feedback stage.
        self._surface_progs = {d: shaders.program(ctx, "surface_vert", "skinned_frag",
                                                  dict(SURFACE=1, **({"DISSOLVE": 1} if d else {})))
                               for d in (False, True)}
        self._surface_feedback = shaders.program(ctx, "surface_vert", varyings=("v_world",))
        self.ground = Ground(ctx)
        self.skeletons = SkeletonDrawer(ctx)
        self._chars: dict[int, SkinnedMeshGPU] = {}
        self._next_id = 0
        self._feedback_fbo = self._feedback_rb = None
        self._released = False
        # reuse: skip drawing into a RenderTarget whose last draw by this
        # renderer had the same inputs (frame, camera, settings, size; see
        # render/frame_key.py), e.g. the player paused.  Off by default: the
        # target must be drawn into by this renderer alone, and GPU data
        # changed behind its back (a character's buffers edited in place)
        # is not in the key.  The player turns it on (ui/app.py).
        self.reuse = False
        self.reused = False       # whether the last draw reused the image
        # flush_early: glFlush once the sky and ground are issued, so that a
        # software rasteriser's threads draw them (its largest pass) while
        # this thread bins the figures and computes the FXAA region (issue 16,
        # render/gl_flush.py).  On a GPU a mid-frame flush buys nothing.
        self.flush_early = is_software(ctx)
        self._generation = 0      # characters added or removed
        self._drawn = weakref.WeakKeyDictionary()   # RenderTarget -> key of its last draw

    # ------------------------------------------------------------ characters
    def add_character(self, mesh, skinning: str = "linear") -> CharacterHandle:
        """Upload a :class:`~morphplayer.core.skinning.SkinnedMesh`'s geometry.

        skinning: ``"linear"`` (blend skinning, the default) or
        ``"dual_quaternion"``."""
        gpu = SkinnedMeshGPU(self.ctx, mesh, self._skin_progs, self._feedback_progs, skinning)
        h = CharacterHandle(self._next_id, mesh.name)
        self._chars[h.id] = gpu
        self._next_id += 1
        self._generation += 1
        return h

    def add_meta_mesh(self, mesh) -> CharacterHandle:
        """Upload a surface :class:`~morphplayer.core.meta_mesh.MetaMesh`; draw it
        with ``CharacterDraw(handle, skin_a_then_b, morph=w)``."""
        gpu = SurfaceMeshGPU(self.ctx, mesh, self._surface_progs, self._surface_feedback)
        h = CharacterHandle(self._next_id, mesh.name)
        self._chars[h.id] = gpu
        self._next_id += 1
        self._generation += 1
        return h

    def remove_character(self, handle: CharacterHandle) -> None:
        self._chars.pop(handle.id).release()
        self._generation += 1

    def character(self, handle: CharacterHandle) -> SkinnedMeshGPU:
        return self._chars[handle.id]

    def skin_on_gpu(self, handle: CharacterHandle, skin: np.ndarray, stretch=None, w: float = 0.0,
                    morph_weights=None) -> np.ndarray:
        """Vertex positions ``(V, 3)`` skinned by the vertex shader (transform
        feedback): what tests compare with the numpy reference (``w``: the
        morph weight of a meta-mesh; ``morph_weights (T,)``: a mesh's morph
        target weights, a meta-mesh's ``(TA + TB,)``; ``(N, V, 3)`` for ``N``
        instances: ``skin (N, J, 4, 4)``, ``w (N,)``, ``morph_weights (N, T)``)."""
        if self._feedback_fbo is None:
            # Draw calls, transform feedback included, need a complete draw
            # framebuffer, and a standalone EGL context has none by default.
            self._feedback_rb = self.ctx.renderbuffer((1, 1))
            self._feedback_fbo = self.ctx.framebuffer([self._feedback_rb])
        self._feedback_fbo.use()
        gpu = self._chars[handle.id]
        if isinstance(gpu, SurfaceMeshGPU):
            return gpu.transform_feedback(skin, w, morph_weights)
        return gpu.transform_feedback(skin, stretch, morph_weights)

    # ------------------------------------------------------------ frame data
    def upload(self, frame: Frame) -> list:
        """Write the poses of ``frame``; returns what :meth:`draw` needs:
        ``[(gpu, instances, complement, CharacterDraw, dissolving)]``."""
        out = []
        for c in _merge_by_handle(frame.characters):
            gpu = self._chars[c.handle.id]
            if isinstance(gpu, SurfaceMeshGPU):
                n = gpu.upload(c.skin, 0.0 if c.morph is None else c.morph, c.morph_weights)
                out.append((gpu, n, False, c, gpu.dissolving))
                continue
            vis = np.asarray(c.visibility, np.float32)
            if np.all(vis <= 0.0):
                continue           # fully dissolved: nothing to upload or draw
            n = gpu.upload(c.skin, vis, c.stretch, c.morph_weights)
            out.append((gpu, n, bool(c.complement), c, bool(np.any(vis < 1.0))))
        return out

    def frame_scale(self, frame: Frame) -> float:
        if frame.scale:
            return float(frame.scale)
        sizes = [self._chars[c.handle.id].size for c in frame.characters]
        for s in frame.skeletons:
            p = np.asarray(s.positions).reshape(-1, 3)
            sizes.append(float((p.max(0) - p.min(0)).max()))
        return max(sizes) if sizes else 1.0

    def _shadow_blobs(self, frame: Frame, drawn: list, scale: float) -> np.ndarray:
        blobs = []
        for gpu, n, _, c, _ in drawn:
            if isinstance(gpu, SurfaceMeshGPU):
                blobs.append(gpu.shadow_blobs(c.skin, frame.ground_height, scale))
                continue
            pts = gpu.posed_joint_positions(np.asarray(c.skin))
            skel = gpu.mesh.skeleton
            parents = skel.parents if skel is not None and skel.num_joints == gpu.num_joints else None
            blobs.append(blobs_for(pts, parents, frame.ground_height, scale,
                                   np.asarray(c.visibility, np.float64)))
        if not drawn or self.settings.show_skeletons:
            for s in frame.skeletons:
                blobs.append(blobs_for(s.positions, s.parents, frame.ground_height, scale))
        return np.concatenate(blobs) if blobs else np.zeros((0, 4), "f4")

    # ------------------------------------------------------------------ draw
    def draw(self, frame: Frame, camera: Camera, target, *, uploaded: list | None = None) -> None:
        """Draw ``frame`` seen by ``camera`` into ``target`` (a
        :class:`RenderTarget` or a moderngl framebuffer).

        ``uploaded``: the result of :meth:`upload` when the caller already
        uploaded (benchmarks time the two apart); otherwise done here."""
        ctx, st = self.ctx, self.settings
        fbo = target.fbo if isinstance(target, RenderTarget) else target
        w, h = fbo.size
        aspect = w / h
        vp = camera.view_projection(aspect)
        eye = camera.eye
        key = None
        if self.reuse and uploaded is None and isinstance(target, RenderTarget):
            g = self.ground
            key = frame_key(self._generation, (w, h), vp, eye, camera.near, camera.far, st,
                            (g.use_mesh, g.clip_sky, g.sky_cache), frame, handle_type=CharacterHandle)
            if key is not None and self._drawn.get(target) == key:
                self.reused = True
                return
        self.reused = False
        if isinstance(target, RenderTarget):
            self._drawn.pop(target, None)     # until this draw is done
        drawn = self.upload(frame) if uploaded is None else uploaded
        key_dir = self._key_direction(camera)
        scale = self.frame_scale(frame)

        # Shadows first: they go into their own small framebuffer.
        center = np.array([camera.target[0], frame.ground_height, camera.target[2]])
        extent = max(camera.distance * 2.5, 4.0 * scale)
        sh = 1.6 * scale + 0.5 * camera.distance   # half-size of the shadow texture
        rect = (float(center[0] - sh), float(center[2] - sh), 1.0 / (2 * sh), 1.0 / (2 * sh))
        if st.show_ground:
            blobs = self._shadow_blobs(frame, drawn if st.show_meshes else [], scale) \
                if st.shadows else np.zeros((0, 4), "f4")
            self.ground.render_shadows(blobs, rect)

        fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.disable(moderngl.BLEND)
        ctx.disable(moderngl.CULL_FACE)
        ctx.enable(moderngl.DEPTH_TEST)
        self.ground.draw(vp, eye, center, extent, nice_spacing(scale), rect,
                         {"ground": _srgb(st.ground), "grid": _srgb(st.grid), "horizon": _srgb(st.horizon),
                          "zenith": _srgb(st.zenith)}, st.show_ground, camera.near, camera.far,
                         fbo=fbo,     # clears it, or copies the cached sky into it
                         sky_view_proj=camera.sky_view_projection(aspect),
                         sky_center=self._sky_center(camera, frame.ground_height))
        if self.flush_early:
            flush()
        if isinstance(target, RenderTarget):   # (numpy: while the ground is rasterised)
            target.aa_region = self._figure_region(frame, drawn, vp, w, h)
        if st.show_meshes:
            vp_bytes = np.ascontiguousarray(vp.T, "f4").tobytes()
            common = {"u_eye": tuple(float(x) for x in eye),
                      "u_key_dir": tuple(float(x) for x in key_dir),
                      "u_key_color": st.key_color, "u_head_color": st.head_color,
                      "u_sky_color": st.sky_light, "u_ground_color": st.ground_light}
            for gpu, n, complement, _, dissolve in drawn:
                if isinstance(gpu, SurfaceMeshGPU):
                    def setup(p, comp):
                        p["u_view_proj"].write(vp_bytes)
                        _set(p, common)
                        _set(p, {"u_complement": comp})
                    gpu.draw(self._surface_progs, n, setup)
                    continue
                p = self._skin_progs[gpu.skinning, dissolve]
                p["u_view_proj"].write(vp_bytes)
                _set(p, common)
                _set(p, {"u_complement": complement})
                gpu.bind_textures(p)
                gpu.draw(p, n, dissolve)   # per material run: colour, texture, culling
        if st.show_skeletons and frame.skeletons:
            self.skeletons.draw(frame.skeletons, vp, eye, key_dir)
        if key is not None:
            self._drawn[target] = key

    def _figure_region(self, frame: Frame, drawn: list, vp: np.ndarray, w: int, h: int):
        """``(x, y, w, h)`` pixels (bottom left origin) holding every drawn
        figure's vertices (skinned on the CPU as the shader does) and a
        3-pixel rim (what FXAA may change), ``(0, 0, 0, 0)`` for none; None
        (the whole image) where no bound is known: skeletons drawn, a figure
        without a vertex bound, a vertex behind the camera."""
        st = self.settings
        if st.show_skeletons and frame.skeletons:
            return None
        if not st.show_meshes or not drawn:
            return (0, 0, 0, 0)
        pts = []
        for gpu, _, _, c, _ in drawn:
            # A meta-mesh at w 0 or 1 (as uploaded this frame) shows one side: its bound alone.
            b = gpu.bounds(c.skin, w=gpu.w) if isinstance(gpu, SurfaceMeshGPU) else gpu.bounds(c.skin, c.stretch)
            if b is None:
                return None
            pts.append(b)
        corners = np.concatenate(pts)
        if corners.size == 0:
            return (0, 0, 0, 0)
        # Clip x, y and w only, and the extremes taken in NDC: the map to
        # pixels is increasing, so it is applied to 4 numbers, not to every
        # point (a frame's bound is ~13,000 points for the demo's meta-mesh;
        # each full-size temporary costs).  A NaN or inf anywhere reaches
        # the extremes, so checking them checks every point.
        # Clip coordinates as rows (3, N), not columns: each reduction then
        # runs over contiguous memory, 6x faster than over a strided column
        # (1.6 -> 0.28 ms for the demo's 13,008 points, issue 16).
        vp = np.asarray(vp, np.float64)[[0, 1, 3]]
        clip = vp[:, :3] @ corners.T + vp[:, 3:]
        cw = clip[2]
        wmin, wmax = cw.min(), cw.max()
        if not (np.isfinite(wmin) and np.isfinite(wmax)) or wmin <= 1e-9:
            return None
        ndc = clip[:2] / cw
        lo, hi = ndc.min(axis=1), ndc.max(axis=1)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return None
        x0, y0 = np.floor((lo * 0.5 + 0.5) * (w, h)) - 3
        x1, y1 = np.ceil((hi * 0.5 + 0.5) * (w, h)) + 3
        x0, y0 = int(max(x0, 0)), int(max(y0, 0))
        x1, y1 = int(min(x1, w)), int(min(y1, h))
        if x1 <= x0 or y1 <= y0:
            return (0, 0, 0, 0)
        if (x1 - x0) * (y1 - y0) > 0.8 * w * h:
            return None
        return (x0, y0, x1 - x0, y1 - y0)

    @staticmethod
    def _sky_center(camera: Camera, ground: float) -> np.ndarray:
        """``center - eye`` (the ground point under the target, from the eye)
        from the camera's angles, distance and target height alone: the same
        bits wherever a following camera has moved (the cached background's
        key, render/ground.py)."""
        d = camera.distance * camera.direction()
        return np.array([-d[0], ground - float(camera.target[1]) - d[1], -d[2]])

    @staticmethod
    def _key_direction(camera: Camera) -> np.ndarray:
        """Key light: above, to the left of and in front of the viewer, so the
        side facing the camera is lit and the form reads from any orbit."""
        d = camera.direction()
        right = np.cross((0.0, 1.0, 0.0), d)
        n = np.linalg.norm(right)
        right = right / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
        k = 0.4 * d - 0.7 * right + np.array([0.0, 0.8, 0.0])
        return k / np.linalg.norm(k)

    # --------------------------------------------------------------- cleanup
    def release(self) -> None:
        """Release every GL object this renderer made (idempotent)."""
        if self._released:
            return
        for gpu in self._chars.values():
            gpu.release()
        self._chars.clear()
        self.ground.release()
        self.skeletons.release()
        if self._feedback_fbo is not None:
            self._feedback_fbo.release()
            self._feedback_rb.release()
        for p in (list(self._skin_progs.values()) + list(self._feedback_progs.values())
                  + list(self._surface_progs.values()) + [self._surface_feedback]):
            p.release()
        self._released = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
