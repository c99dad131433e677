"""The 3D view: the Renderer draws the Session's frame into an offscreen
target, which imgui shows as an image; mouse drags over it move the camera.

The target has the panel's size in framebuffer pixels (HiDPI) and is made
again only when that size changes.
"""
from __future__ import annotations

import moderngl
import numpy as np
from imgui_bundle import imgui

from ...render import RenderTarget
from ...render.gl_flush import flush
from .. import state as ui_state
from ...player import protocol
from .base import Panel


class ViewportPanel(Panel):
    title = "Viewport"

    def __init__(self, app):
        super().__init__(app)
        self.target: RenderTarget | None = None
        self._tex_ref = None
        self.handles: dict = {}        # character key -> renderer handle
        self.frame_all_next = True
        self.rect = (0.0, 0.0, 1.0, 1.0)   # x, y, w, h of the image, display units
        self.last_frame = None
        self.show_overlay = True
        self.twist_gizmo = None        # the Alignment panel's twist handle (made on first draw)
        self.morph = None              # "surface" / "dissolve" / None: surface where both have meshes
        self._meta_for = None          # (rig, kind) the meta-mesh handle was last settled for
        self._morph_of = None          # the session whose scene file set ``morph``
        self._px = None                # the image's size in pixels at the last layout
        self._px_before = None         # ... and at the layout before it
        self._kicked = None            # the size the view was drawn at this frame by kick()
        self._resolve_pending = False
        app.state.on_session_changed(self.session_changed)

    # --------------------------------------------------------- characters
    def session_changed(self, change) -> None:
        """The state's event: the old meshes go, the session's are uploaded; a
        session changed in place (a figure replaced) is framed again."""
        self.drop_characters()
        self.bind_characters()
        if not change.new:
            self.frame_all_next = True

    def bind_characters(self) -> None:
        """Upload the session's meshes (once per scene)."""
        s = self.app.session
        if s is None:
            return
        if s is not self._morph_of:    # a new scene: its file's choice, if it makes one
            self._morph_of = s
            self.morph = s.morph if protocol.is_morph(s) else None
        for key, mesh in s.meshes.items():
            if mesh is not None:
                self.handles[key] = self.app.renderer.add_character(mesh)
        self._bind_meta_mesh()

    def drop_characters(self) -> None:
        for h in self.handles.values():
            self.app.renderer.remove_character(h)
        self.handles.clear()
        self._meta_for = None

    def morph_kind(self) -> str:
        """The morph the view draws: the choice, where the session allows it."""
        from ...render.session_frames import morph_kind
        s = self.app.session
        if s is None or not hasattr(s, "rig"):
            return "dissolve"
        try:
            return morph_kind(s, self.morph)
        except ValueError:
            return "dissolve"

    def _bind_meta_mesh(self) -> None:
        """(Re)build the surface meta-mesh when the surface morph is drawn and
        the session's rig changed (a new map, twist or pose); the
        correspondence is cached on disk, so a rig seen before is quick.  A
        failed build is reported once per rig and the dissolve drawn."""
        from ...render.session_frames import META_KEY, session_meta_mesh
        s = self.app.session
        kind = self.morph_kind()
        key = (getattr(s, "rig", None), kind)
        if self._meta_for is not None and self._meta_for[0] is key[0] and self._meta_for[1] == kind:
            return
        self._meta_for = key
        if META_KEY in self.handles:
            self.app.renderer.remove_character(self.handles.pop(META_KEY))
        if kind == "surface":
            ok, sm = self.app.guarded("surface morph", session_meta_mesh, s)
            if ok:
                self.handles[META_KEY] = self.app.renderer.add_meta_mesh(sm.mesh)

    # ---------------------------------------------------------------- draw
    def draw(self) -> None:
        imgui.push_style_var(imgui.StyleVar_.window_padding, imgui.ImVec2(0, 0))
        # No background: the image covers the window (one full-area quad less to blend).
        opened, _ = imgui.begin(self.title, None, imgui.WindowFlags_.no_scrollbar
                                | imgui.WindowFlags_.no_scroll_with_mouse | imgui.WindowFlags_.no_background)
        imgui.pop_style_var()
        if opened:
            self._draw_view()
        imgui.end()

    def kick(self) -> bool:
        """Draw the 3D view now, before the UI is built, at the size the
        panel had last frame, and flush it to the rasteriser (issue 16): on
        llvmpipe its worker threads then rasterise the view while Python
        builds the panels.  The FXAA resolve waits until :meth:`finish_view`
        (it copies the image: a blit makes llvmpipe wait for every pixel).
        Whether it drew; :meth:`draw` draws again if the size changed."""
        self._kicked = None
        # Only once the size has held for two layouts: while the layout
        # settles (the first frames) or the window is being resized, a kicked
        # view would be drawn again at the new size in the same frame.
        if self.target is None or self._px is None or self._px != self._px_before:
            return False
        self._render(self._px)
        flush()
        self._kicked = self._px
        return True

    def finish_view(self) -> None:
        """The kicked view's resolve (FXAA), once the UI is built; flushed, so
        that it is rasterised while the UI's draw lists are compared and uploaded."""
        if self._resolve_pending:
            self._resolve_pending = False
            self.target.resolve()
            flush()

    def _render(self, px) -> None:
        """Evaluate the session and draw it into the target (``px`` pixels)."""
        app = self.app
        self._ensure_target(px)
        frame = None
        if app.session is not None:
            self._bind_meta_mesh()
            ok, frame = app.guarded("evaluate", ui_state.render_frame, app.session, self.handles)
            if not ok:
                frame = None
        self.last_frame = frame
        if frame is not None:
            if self.frame_all_next:
                self.frame_all()
                self.frame_all_next = False
            app.camera.update_follow(frame.follow)
        if frame is None:
            from ...render import Frame
            frame = Frame()
        app.renderer.draw(frame, app.camera.camera, self.target)

    def _draw_view(self) -> None:
        app = self.app
        io = imgui.get_io()
        avail = imgui.get_content_region_avail()
        w, h = max(int(avail.x), 1), max(int(avail.y), 1)
        sx, sy = io.display_framebuffer_scale.x, io.display_framebuffer_scale.y
        px = (max(int(w * sx), 1), max(int(h * sy), 1))
        pos = imgui.get_cursor_screen_pos()
        self.rect = (pos.x, pos.y, float(w), float(h))
        self._px_before, self._px = self._px, px
        settings = app.renderer.settings
        if self._kicked == px:        # drawn at the frame's start (App.frame): resolved after the UI
            self._resolve_pending = True
        else:                         # not kicked, or the panel's size changed: draw now
            self._render(px)
            self.target.resolve()
        self._kicked = None
        imgui.image(self._tex_ref, imgui.ImVec2(w, h), imgui.ImVec2(0, 1), imgui.ImVec2(1, 0))
        # The twist handle of the joint selected in the Alignment panel; while the
        # mouse is on it, the camera stays put.
        if self.twist_gizmo is None:
            from ..gizmo import TwistGizmo
            self.twist_gizmo = TwistGizmo(app)
        on_gizmo = self.twist_gizmo.draw(self.rect, px[0] / px[1])
        # An invisible button over the image owns the mouse for camera drags --
        # except on the handle: ImGuizmo starts a drag only when no item was
        # hovered, so the button is left out while the mouse is on it.
        imgui.set_cursor_screen_pos(pos)
        if on_gizmo:
            imgui.dummy(imgui.ImVec2(w, h))
        else:
            imgui.invisible_button("##view3d", imgui.ImVec2(w, h),
                                   imgui.ButtonFlags_.mouse_button_left | imgui.ButtonFlags_.mouse_button_right
                                   | imgui.ButtonFlags_.mouse_button_middle)
            self._mouse(h)
        if self.show_overlay:
            self._overlay(pos, settings)

    def _ensure_target(self, px) -> None:
        if self.target is not None and self.target.size == px:
            return
        if self.target is not None:
            self.app.gui.unregister_texture(self.target.texture)
            self.target.release()
        self.target = RenderTarget(self.app.ctx, px, samples=4, aa="auto")   # FXAA on llvmpipe, MSAA on a GPU
        # Shown 1:1: nearest sampling gives the same pixels, cheaper; and it is opaque.
        self.target.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._tex_ref = self.app.gui.register_texture(self.target.texture, opaque=True)

    def _mouse(self, h: float) -> None:
        io = imgui.get_io()
        cam = self.app.camera
        if imgui.is_item_active():
            d = io.mouse_delta
            if d.x or d.y:
                if imgui.is_mouse_down(imgui.MouseButton_.left) and not io.key_shift:
                    cam.orbit(d.x, d.y)
                else:
                    cam.pan(d.x, d.y, h)
        if imgui.is_item_hovered() and io.mouse_wheel:
            cam.zoom(io.mouse_wheel)

    def _overlay(self, pos, settings) -> None:
        s = self.app.session
        dl = imgui.get_window_draw_list()
        x, y = pos.x + 10, pos.y + 8
        lines = []
        if s is None:
            lines.append("No scene open")
        else:
            lines.extend(protocol.overlay_lines(s))
        if self.app.show_timing:
            lines.append(f"{self.app.last_frame_ms:.1f} ms/frame")
        for k, line in enumerate(lines):
            dl.add_text(imgui.ImVec2(x + 1, y + 1 + k * imgui.get_text_line_height_with_spacing()),
                        imgui.get_color_u32(imgui.ImVec4(0, 0, 0, 0.6)), line)
            dl.add_text(imgui.ImVec2(x, y + k * imgui.get_text_line_height_with_spacing()),
                        imgui.get_color_u32(imgui.ImVec4(1, 1, 1, 0.92)), line)

    # --------------------------------------------------------------- camera
    def frame_all(self) -> None:
        """Fit the camera to what is drawn: the current pose when following
        the root (the camera travels with it), else the whole clip's path."""
        s = self.app.session
        if s is None:
            return
        follow = self.app.camera.follow
        ok, box = self.app.guarded("frame all", s.bounds, None, 9, follow)
        if ok and box is not None:
            lo, hi = box
            if follow:      # the largest pose over the clip, around where the root is now
                f = self.last_frame
                root = np.asarray(f.follow) * np.array([1.0, 0.0, 1.0]) if f is not None and \
                    f.follow is not None else np.zeros(3)
                lo, hi = lo + root, hi + root
            _, _, w, h = self.rect
            self.app.camera.frame_all(lo, hi, max(w, 1.0) / max(h, 1.0))

    def shortcuts(self) -> None:
        if imgui.is_key_pressed(imgui.Key.f, False):
            self.frame_all()

    def view_menu(self) -> None:
        st = self.app.renderer.settings
        _, st.show_meshes = imgui.menu_item("Meshes", "", st.show_meshes)
        _, st.show_skeletons = imgui.menu_item("Skeletons", "", st.show_skeletons)
        _, st.show_ground = imgui.menu_item("Ground", "", st.show_ground)
        _, st.shadows = imgui.menu_item("Shadows", "", st.shadows)
        if imgui.begin_menu("Morph"):
            kind = self.morph_kind()
            for k, label in (("surface", "Surface (one mesh changes shape)"), ("dissolve", "Dissolve (dithered)")):
                if imgui.menu_item(label, "", kind == k)[0]:
                    self.morph = k
            imgui.end_menu()
        s = self.app.session
        if s is not None and hasattr(s, "set_limits"):
            # joint limits in the morph window; the joints they hold are drawn red on the skeleton
            changed, on = imgui.menu_item("Joint limits", "", bool(s.limits_on))
            if changed:
                s.set_limits(on)
        imgui.separator()
        changed, follow = imgui.menu_item("Follow root", "", self.app.camera.follow)
        if changed:
            self.app.camera.set_follow(follow)
        if imgui.menu_item_simple("Frame all", "F"):
            self.frame_all()
        _, self.show_overlay = imgui.menu_item("Overlay", "", self.show_overlay)

    def release(self) -> None:
        if self.target is not None:
            self.app.gui.unregister_texture(self.target.texture)
            self.target.release()
            self.target = None
        self.drop_characters()
