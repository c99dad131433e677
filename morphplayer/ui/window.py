"""The interactive window: glfw, OpenGL 3.3 core, vsync, resizable, HiDPI-aware.

:func:`run_window` opens the window, makes an :class:`~morphplayer.ui.app.App`
on its context and runs the frame loop until the window closes (or, for
scripted use, ``exit_after`` frames, saving a screenshot of the window).

HiDPI: imgui works in window coordinates (``glfw.get_window_size``) and
draws into the framebuffer's pixels (``get_framebuffer_size``; twice as many
on a Retina display); where the platform instead reports a content scale
with a 1:1 framebuffer (Windows, X11 with scaling), the UI's fonts and
sizes are scaled by it.
"""
from __future__ import annotations

import time
from pathlib import Path

from imgui_bundle import imgui  # noqa: F401  (sets up the glfw library path before glfw is imported)

import glfw

from ..errors import InputError
from ..render.png import save_readback_png

SCRIPTED_DT = 1.0 / 60.0   # clock step of --exit-after runs, so they are reproducible


class NoDisplay(InputError):
    """glfw could not open a window (no display, no OpenGL 3.3)."""

    def __init__(self, message: str):
        super().__init__("display", message)


_glfw_errors: list = []


def _on_glfw_error(code, description):
    text = description.decode("utf-8", "replace") if isinstance(description, bytes) else str(description)
    _glfw_errors.append(text)


def init_glfw() -> str | None:
    """Initialise glfw; returns None on success or why it failed (no display)."""
    glfw.ERROR_REPORTING = "ignore"   # we report errors ourselves, as one line
    glfw.set_error_callback(_on_glfw_error)
    _glfw_errors.clear()
    if glfw.init():
        return None
    return _glfw_errors[-1] if _glfw_errors else "glfw could not be initialised"


def _open_window(size, title: str):
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)     # required on macOS
    glfw.window_hint(glfw.RESIZABLE, True)
    glfw.window_hint(glfw.SCALE_TO_MONITOR, True)          # Windows / X11 HiDPI
    glfw.window_hint(glfw.COCOA_RETINA_FRAMEBUFFER, True)  # macOS HiDPI
    glfw.window_hint(glfw.SAMPLES, 0)                      # the 3D view has its own MSAA
    glfw.window_hint(glfw.DEPTH_BITS, 0)
    _glfw_errors.clear()
    win = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
    if not win:
        why = _glfw_errors[-1] if _glfw_errors else "unknown reason"
        raise NoDisplay(f"cannot open an OpenGL 3.3 core window ({why})")
    return win


def ui_scale(window) -> float:
    """Scale for fonts and sizes: the content scale the framebuffer does not
    already provide."""
    ws = glfw.get_window_size(window)
    fs = glfw.get_framebuffer_size(window)
    cx, _ = glfw.get_window_content_scale(window)
    fb = fs[0] / ws[0] if ws[0] else 1.0
    return max(1.0, round(cx / max(fb, 1e-6), 2))


def run_window(scene=None, *, size=(1280, 720), exit_after: int | None = None,
               screenshot=None, autosave: float | None = 5.0, vsync: bool = True,
               play: bool = False, report_timing=None, start_time: float | None = None,
               on_open=None) -> int:
    """Open the player window; returns the number of frames drawn.

    exit_after: close after this many frames (the clock then steps
    :data:`SCRIPTED_DT` per frame); screenshot: PNG written from the last
    frame; report_timing: called with the per-frame milliseconds at exit;
    on_open: called with the App once the scene opened (command-line settings).
    """
    from ..render.context import wrap_current_context
    from .app import App
    from .input import GlfwInput

    why = init_glfw()
    if why is not None:
        raise NoDisplay(f"no display to open a window on ({why})")
    app = None
    try:
        win = _open_window(size, "morphplayer")
        glfw.make_context_current(win)
        glfw.swap_interval(1 if vsync and exit_after is None else 0)
        ctx = wrap_current_context()
        app = App(ctx, scale=ui_scale(win), autosave=autosave)
        inp = GlfwInput(win, on_drop=app.drop_files)
        if scene is not None:
            if not app.open_scene(scene) and exit_after is not None:
                # Scripted: a scene that fails to load is a failed run, said on one line.
                e = app.last_exception
                raise e if isinstance(e, InputError) else InputError(scene, app.last_error or "cannot open")
            if app.session is not None and on_open is not None:
                on_open(app)
            if app.session is not None and start_time is not None:
                app.session.seek(start_time)
            if app.session is not None and play:
                app.session.play()
        last = time.perf_counter()
        frame_ms = []
        seen_events, quiet_frames = -1, 0
        while True:
            # Idle (paused, no input, nothing running): sleep until an event instead of
            # redrawing the same picture; imgui gets a few frames after each input to settle.
            if exit_after is None and not app.busy and inp.events == seen_events and quiet_frames > 3:
                glfw.wait_events_timeout(0.25)
            glfw.poll_events()
            if inp.events != seen_events:
                seen_events, quiet_frames = inp.events, 0
            else:
                quiet_frames += 1
            if glfw.window_should_close(win) or app.quit_requested:
                break
            ws = glfw.get_window_size(win)
            fs = glfw.get_framebuffer_size(win)
            if fs[0] == 0 or fs[1] == 0:        # minimised: nothing to draw
                glfw.wait_events_timeout(0.1)
                last = time.perf_counter()
                continue
            now = time.perf_counter()
            dt = SCRIPTED_DT if exit_after is not None else now - last
            last = now
            scale = (fs[0] / max(ws[0], 1), fs[1] / max(ws[1], 1))
            app.frame(ctx.screen, ws, dt, scale, pixels=fs)
            frame_ms.append(app.last_frame_ms)
            if exit_after is not None and app.frame_count >= exit_after:
                if screenshot is not None:
                    ctx.finish()
                    save_readback_png(screenshot, ctx.screen.read(viewport=(0, 0, fs[0], fs[1]), components=3,
                                                         alignment=1), fs)
                break
            glfw.swap_buffers(win)
        if report_timing is not None and frame_ms:
            report_timing(frame_ms)
        return app.frame_count
    finally:
        if app is not None:
            app.close()
        glfw.terminate()


def screenshot_path(p) -> Path:
    p = Path(p)
    if p.suffix.lower() != ".png":
        raise InputError(p, "a screenshot is written as PNG: give a .png file name")
    return p
