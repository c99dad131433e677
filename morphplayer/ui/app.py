"""The player's UI: one :class:`App` per GL context, drawn into any framebuffer.

    app = App(ctx)                         # ctx: moderngl (window or EGL)
    app.open_scene("assets/demo.scene.json")
    app.frame(framebuffer, (1280, 720), dt)  # once per displayed frame
    app.close()

Each :meth:`App.frame` polls finished background jobs, advances the
session's clock, builds the imgui frame (dock space, panels, the 3D view,
which renders through :class:`~morphplayer.render.Renderer` into an offscreen
target shown as an image) and draws imgui's draw data into the framebuffer.
The window (:mod:`morphplayer.ui.window`) and the tests
(:mod:`morphplayer.ui.testing`) call the same method; only where the input
events come from differs.

The UI is thin: panels read the :class:`~morphplayer.player.session.Session`
and call its intent methods; edits to the correspondence and twists go
through :class:`~morphplayer.ui.history.History` so they can be undone.
Bad input never raises out of a frame: :meth:`App.report` shows it in the
status bar and the error list, and the state stays as it was.
"""
from __future__ import annotations

import time
import traceback
from pathlib import Path

import moderngl
from imgui_bundle import imgui, implot

from ..core import kernels, plant_kernels
from ..errors import InputError
from ..render import Renderer
from ..render.png import save_readback_png
from . import style
from .camera_control import CameraControl
from .history import History
from .jobs import Jobs
from .state import UIState

DOCK_ID = 0x6D6F7270   # any fixed id: the layout is rebuilt from it on start
WINDOWS = ("Viewport", "Characters", "Correspondence", "Alignment", "Transition", "Playback", "Capture")


class Message:
    __slots__ = ("text", "level", "when")

    def __init__(self, text: str, level: str, when: float):
        self.text, self.level, self.when = text, level, when


class App:
    """The player UI.

    ctx: moderngl context; scale: HiDPI content scale (fonts and sizes);
    autosave: seconds between autosaves of a changed scene (None: off).
    """

    def __init__(self, ctx: moderngl.Context, *, scale: float = 1.0, autosave: float | None = 5.0):
        from ..render.imgui_renderer import ImguiRenderer
        from .panels import build_panels

        # The compiled per-frame kernel loads in the background from the start,
        # overlapping the UI's set-up and the scene's load (numba's import holds
        # the GIL in stretches: begun later it stalls a playing frame by ~60 ms);
        # frames use the numpy path until it is ready.  The contacts' chain
        # kernels (re-planting after a setting change) follow the same way.
        kernels.warm_up()
        plant_kernels.warm_up()
        self.ctx = ctx
        self.scale = float(scale)
        self._imgui = imgui.create_context()
        imgui.set_current_context(self._imgui)
        self._implot = implot.create_context()
        io = imgui.get_io()
        io.config_flags |= imgui.ConfigFlags_.docking_enable
        io.set_ini_filename(None)             # the layout is ours; nothing written to cwd
        io.config_windows_move_from_title_bar_only = True
        style.setup(self.scale)
        self.gui = ImguiRenderer(ctx)
        self.renderer = Renderer(ctx)
        self.renderer.reuse = True    # paused, nothing changed: the last 3D image (issue 16)
        self.camera = CameraControl()
        self.history = History()
        self.jobs = Jobs(report=self.report)
        self.state = UIState()               # the session shown and its session-changed event
        self.messages: list[Message] = []
        self.last_exception: Exception | None = None
        self.autosave_every = autosave
        self.autosaver = None
        self.panels = build_panels(self)
        self.frame_count = 0
        self.time = 0.0                        # wall-clock seconds of UI time
        self.last_frame_ms = 0.0
        self.show_timing = True                # off for golden images (the numbers vary)
        # The 3D view drawn before the UI is built, so that a software
        # rasteriser's threads draw it while Python builds the panels (issue 16;
        # ViewportPanel.kick).  Off: drawn where the panel is built (the same pixels).
        self.kick_early = True
        self._layout_built = False
        self.bring_to_front: set = {"Transition", "Correspondence"}   # tabs shown first
        self.focus_taken = False
        self.quit_requested = False
        self.want_window_screenshot: Path | None = None
        self._closed = False

    # ------------------------------------------------------------ messages
    def report(self, error, context: str | None = None) -> None:
        """Show an error (an exception or a string) in the UI; never raises."""
        bug = isinstance(error, BaseException) and not isinstance(error, InputError)
        if isinstance(error, InputError):
            text = str(error)
        elif bug:
            text = f"{type(error).__name__}: {error}"
        else:
            text = str(error)
        if context:
            text = f"{context}: {text}"
        last = self.messages[-1] if self.messages else None
        if last is not None and last.text == text and last.level == "error":
            last.when = self.time          # the same error every frame: one message, kept fresh
            return
        if bug:                            # a bug, not bad input: the traceback helps whoever reports it
            traceback.print_exception(type(error), error, error.__traceback__)
        self.messages.append(Message(text, "error", self.time))
        del self.messages[:-50]

    def info(self, text: str) -> None:
        self.messages.append(Message(text, "info", self.time))
        del self.messages[:-50]

    @property
    def last_error(self) -> str | None:
        for m in reversed(self.messages):
            if m.level == "error":
                return m.text
        return None

    def guarded(self, what: str, fn, *args, **kwargs):
        """Run ``fn``; report (and swallow) any error.  Returns (ok, result)."""
        try:
            return True, fn(*args, **kwargs)
        except Exception as e:  # noqa: BLE001 - the UI must not crash on bad input
            self.last_exception = e
            self.report(e, what)
            return False, None

    # ------------------------------------------------------------- scenes
    def open_scene(self, path, *, background: bool = False) -> bool:
        """Load a scene file; on failure the error shows in the UI, the
        current scene stays, ``last_exception`` holds it and False is returned."""
        from . import scene_io
        path = Path(path)

        def done(session):
            self.set_session(session, path)
            from .panels.files import display_path
            self.info(f"opened {display_path(path)}")

        if background:
            self.jobs.submit(f"open {path.name}", lambda job: scene_io.load_session(path),
                             on_done=done, on_error=lambda e: self.report(e, f"open {path.name}"))
            return True
        ok, session = self.guarded(f"open {path.name}", scene_io.load_session, path)
        if ok:
            done(session)
        return ok

    @property
    def session(self):
        """The session shown (:attr:`state`'s)."""
        return self.state.session

    @property
    def scene_path(self) -> Path | None:
        return self.state.scene_path

    @scene_path.setter
    def scene_path(self, path) -> None:
        self.state.scene_path = Path(path) if path is not None else None

    def set_session(self, session, path: Path | None = None, keep_camera: bool = False) -> None:
        from ..player import protocol
        view = self.panels["viewport"]
        self.state.set_session(session, path)   # the panels follow (viewport: meshes; correspondence: map)
        self.history.clear()
        # Meshes when there are meshes; the skeleton where a character has none.
        n_mesh = len(session.meshes)
        n_chars = len(session.characters)
        # (unless the scene file saved the user's choice, with playback options).
        saved = session.view
        self.renderer.settings.show_meshes = bool(saved.get("meshes", True))
        self.renderer.settings.show_skeletons = bool(saved.get("skeletons", n_mesh < n_chars))
        if "speed" in saved:
            session.set_speed(saved["speed"])
        if "loop" in saved:
            session.set_loop(saved["loop"])
        if not keep_camera:
            view.frame_all_next = True
            cam = protocol.camera_settings(session)
            if cam:
                self.camera.from_dict(cam)
        if self.autosave_every is not None and self.scene_path is not None:
            from .autosave import Autosaver
            if self.autosaver is not None:
                self.autosaver.close()
            self.autosaver = Autosaver(self, self.scene_path, self.autosave_every)

    def save_scene(self, path=None) -> bool:
        from . import scene_save
        path = Path(path) if path is not None else self.scene_path
        if self.session is None or path is None:
            self.report("nothing to save: no scene is open" if self.session is None else
                        "choose a file name to save the scene")
            return False
        # The scene is serialised now (a consistent snapshot) and written in the background.
        ok, files = self.guarded(f"save {path.name}", scene_save.scene_files, self, path)
        if not ok:
            return False
        if path != self.scene_path and self.autosave_every is not None:
            from .autosave import Autosaver
            self.autosaver = Autosaver(self, path, self.autosave_every)
        self.scene_path = path
        self.jobs.submit(f"save {path.name}", lambda job: scene_save.write_files(files),
                         on_done=lambda _: self.info(f"saved {path}"),
                         on_error=lambda e: self.report(e, f"save {path.name}"))
        return True

    def mark_dirty(self) -> None:
        """Something the scene file holds changed: autosave it soon."""
        if self.autosaver is not None:
            self.autosaver.mark_dirty()

    def drop_files(self, paths) -> None:
        """Files dropped on the window: a scene opens, a map loads, motions
        and meshes replace a character (the characters panel decides)."""
        self.panels["characters"].dropped(paths)

    # -------------------------------------------------------------- edits
    def edit(self, label: str, do, undo) -> bool:
        """Apply an undoable edit (``do``/``undo`` call Session intents).
        A failing ``do`` is reported and nothing is recorded."""
        ok, _ = self.guarded(label, do)
        if ok:
            self.history.push(label, do, undo)
            self.mark_dirty()
        return ok

    def set_transition(self, **changes) -> bool:
        """Change the transition settings (not an undo step)."""
        from . import transition_query
        ok, _ = self.guarded("transition", transition_query.set_transition, self.session, **changes)
        if ok:
            self.mark_dirty()
        return ok

    def undo(self) -> None:
        ok, _ = self.guarded("undo", self.history.undo)
        if ok:
            self.mark_dirty()

    def redo(self) -> None:
        ok, _ = self.guarded("redo", self.history.redo)
        if ok:
            self.mark_dirty()

    # -------------------------------------------------------------- frame
    def frame(self, framebuffer: moderngl.Framebuffer, size, dt: float,
              fb_scale=(1.0, 1.0), pixels=None) -> None:
        """Build and draw one UI frame into ``framebuffer``.

        size: ``(w, h)`` in display units (window coordinates); the
        framebuffer holds ``pixels`` (default ``size * fb_scale``) pixels."""
        t0 = time.perf_counter()
        imgui.set_current_context(self._imgui)
        implot.set_current_context(self._implot)
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(float(size[0]), float(size[1]))
        io.display_framebuffer_scale = imgui.ImVec2(float(fb_scale[0]), float(fb_scale[1]))
        dt = float(min(max(dt, 1e-4), 0.25))   # a stall must not jump the clock
        io.delta_time = dt
        self.time += dt
        self.jobs.poll()
        if self.session is not None:
            self.guarded("play", self.session.advance, dt)
        view = self.panels["viewport"]
        if self.kick_early:
            self.guarded("3D view", view.kick)
        imgui.new_frame()
        self.focus_taken = False
        try:
            self._main_menu()
            self._dock_space()
            for panel in self.panels.values():
                state = imgui.internal.ErrorRecoveryState()
                imgui.internal.error_recovery_store_state(state)
                try:
                    panel.draw()
                except Exception as e:  # noqa: BLE001 - one panel's bug must not take the app down
                    self.report(e, panel.title)
                    _recover(state)
            self._status_bar()
            self._shortcuts()
        finally:
            imgui.render()
        view.finish_view()
        if pixels is None:
            pixels = (int(round(size[0] * fb_scale[0])), int(round(size[1] * fb_scale[1])))
        framebuffer.use()
        self.ctx.viewport = (0, 0, int(pixels[0]), int(pixels[1]))
        self.ctx.scissor = None
        # The docked panels' background (see Panel.begin) is the clear colour; the
        # renderer redraws only what changed since the last frame (imgui_damage).
        self.gui.render(imgui.get_draw_data(), framebuffer, background=style.WINDOW_BG)
        if self.want_window_screenshot is not None:
            self._window_screenshot(framebuffer, pixels)
        if self.autosaver is not None:
            self.autosaver.tick()
        self.frame_count += 1
        self.last_frame_ms = (time.perf_counter() - t0) * 1e3

    def _window_screenshot(self, framebuffer, pixels) -> None:
        path, self.want_window_screenshot = self.want_window_screenshot, None
        data = framebuffer.read(viewport=(0, 0, int(pixels[0]), int(pixels[1])), components=3, alignment=1)
        cap = self.panels["capture"]
        self.jobs.submit(f"save {path.name}", lambda job: save_readback_png(path, data, pixels),
                         on_done=cap._saved, on_error=lambda e: self.report(e, "screenshot"))

    # -------------------------------------------------------------- layout
    def _dock_space(self) -> None:
        vp = imgui.get_main_viewport()
        if not self._layout_built:
            self._build_layout(vp)
            self._layout_built = True
        # Passthru: the host window draws no background (the docked panels and the
        # 3D view cover everything); a full-screen quad less costs ~5 ms on llvmpipe.
        # The host and the dock nodes would fill the screen with the window
        # background again: the frame's clear colour is that background already.
        imgui.push_style_color(imgui.Col_.window_bg, imgui.ImVec4(0, 0, 0, 0))
        imgui.dock_space_over_viewport(DOCK_ID, vp, imgui.DockNodeFlags_.passthru_central_node)
        imgui.pop_style_color()

    def _build_layout(self, vp) -> None:
        dk = imgui.internal
        dk.dock_builder_remove_node(DOCK_ID)
        dk.dock_builder_add_node(DOCK_ID, imgui.internal.DockNodeFlagsPrivate_.dock_space)
        dk.dock_builder_set_node_size(DOCK_ID, vp.work_size)
        left, rest = _split(DOCK_ID, imgui.Dir.left, 0.28)
        right, center = _split(rest, imgui.Dir.right, 0.30)
        # The playback strip: its controls and timeline need about 110 units, whatever the height.
        h = max(vp.work_size.y, 1.0)
        bottom, center = _split(center, imgui.Dir.down, min(max(112.0 * self.scale / h, 0.15), 0.4))
        for name in ("Correspondence", "Characters", "Alignment"):
            dk.dock_builder_dock_window(name, left)
        for name in ("Transition", "Capture"):
            dk.dock_builder_dock_window(name, right)
        dk.dock_builder_dock_window("Playback", bottom)
        dk.dock_builder_dock_window("Viewport", center)
        node = dk.dock_builder_get_node(center)
        if node is not None:
            node.local_flags |= imgui.internal.DockNodeFlagsPrivate_.no_tab_bar
        dk.dock_builder_finish(DOCK_ID)

    def _main_menu(self) -> None:
        if not imgui.begin_main_menu_bar():
            return
        if imgui.begin_menu("File"):
            if imgui.menu_item_simple("Open scene...", "Ctrl+O"):
                self.panels["characters"].open_scene_dialog()
            if imgui.menu_item_simple("Save scene", "Ctrl+S", enabled=self.session is not None):
                self.save_scene()
            if imgui.menu_item_simple("Save scene as...", enabled=self.session is not None):
                self.panels["characters"].save_scene_dialog()
            imgui.separator()
            if imgui.menu_item_simple("Quit", "Ctrl+Q"):
                self.quit_requested = True
            imgui.end_menu()
        if imgui.begin_menu("Edit"):
            if imgui.menu_item_simple(f"Undo {self.history.undo_label or ''}", "Ctrl+Z",
                                      enabled=self.history.can_undo):
                self.undo()
            if imgui.menu_item_simple(f"Redo {self.history.redo_label or ''}", "Ctrl+Y",
                                      enabled=self.history.can_redo):
                self.redo()
            imgui.end_menu()
        if imgui.begin_menu("View"):
            self.panels["viewport"].view_menu()
            imgui.end_menu()
        imgui.end_main_menu_bar()

    def _status_bar(self) -> None:
        flags = (imgui.WindowFlags_.no_scrollbar | imgui.WindowFlags_.no_saved_settings
                 | imgui.WindowFlags_.menu_bar)
        h = imgui.get_frame_height()
        if imgui.internal.begin_viewport_side_bar("##status", imgui.get_main_viewport(),
                                                  imgui.Dir.down, h, flags):
            if imgui.begin_menu_bar():
                msg = self.messages[-1] if self.messages else None
                if msg is not None and self.time - msg.when < 30.0:
                    col = style.ERROR if msg.level == "error" else style.MUTED
                    imgui.text_colored(imgui.ImVec4(*col), msg.text)
                else:
                    imgui.text_disabled(self._scene_label())
                for job in self.jobs.running():
                    imgui.same_line()
                    imgui.text_disabled(f"   {job.label}")
                    imgui.same_line()
                    imgui.progress_bar(job.progress, imgui.ImVec2(120 * self.scale, 0))
                imgui.end_menu_bar()
        imgui.end()

    def _scene_label(self) -> str:
        if self.session is None:
            return "no scene: File > Open scene, or drop a scene / BVH / glTF file on the window"
        name = self.scene_path.name if self.scene_path else "(unsaved scene)"
        return f"{name}    {self.last_frame_ms:.1f} ms/frame" if self.show_timing else name

    def _shortcuts(self) -> None:
        io = imgui.get_io()
        if io.want_text_input:
            return
        K = imgui.Key
        ctrl = io.key_ctrl
        if ctrl and imgui.is_key_pressed(K.z, False):
            self.redo() if io.key_shift else self.undo()
        elif ctrl and imgui.is_key_pressed(K.y, False):
            self.redo()
        elif ctrl and imgui.is_key_pressed(K.s, False):
            self.save_scene()
        elif ctrl and imgui.is_key_pressed(K.o, False):
            self.panels["characters"].open_scene_dialog()
        elif ctrl and imgui.is_key_pressed(K.q, False):
            self.quit_requested = True
        elif not ctrl:
            self.panels["playback"].shortcuts()
            self.panels["viewport"].shortcuts()

    @property
    def busy(self) -> bool:
        """Whether the next frame differs without any input (playing, recording,
        jobs running): the window loop sleeps when it is not."""
        s = self.session
        return bool((s is not None and getattr(s, "playing", False))
                    or self.panels["capture"].recording is not None
                    or self.jobs.running() or self.want_window_screenshot is not None)

    # ------------------------------------------------------------ cleanup
    def close(self) -> None:
        """Autosave (if on), stop jobs and release every GL object."""
        if self._closed:
            return
        self._closed = True
        imgui.set_current_context(self._imgui)
        if self.autosaver is not None:
            self.autosaver.close(final=True)
        self.jobs.shutdown()
        for panel in self.panels.values():
            rel = getattr(panel, "release", None)
            if rel is not None:
                rel()
        self.renderer.release()
        self.gui.release()
        implot.destroy_context(self._implot)
        imgui.destroy_context(self._imgui)


def _split(node, direction, ratio):
    """(node at ``direction``, the rest)."""
    r = imgui.internal.dock_builder_split_node(node, direction, ratio)
    return r.id_at_dir, r.id_at_opposite_dir


def _recover(state) -> None:
    """After a panel raised mid-window, close what it left open so imgui's
    stacks stay balanced (imgui would otherwise assert at render)."""
    io = imgui.get_io()
    was = io.config_error_recovery_enable_assert
    io.config_error_recovery_enable_assert = False
    try:
        imgui.internal.error_recovery_try_to_recover_state(state)
    finally:
        io.config_error_recovery_enable_assert = was
