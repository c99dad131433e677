"""Capture: a screenshot of the 3D view or the whole window (PNG), and an MP4
of the clip as the 3D view shows it.

Recording renders the clip frame by frame at a fixed rate (so the video
does not depend on how fast this machine draws), a few frames per UI frame
on the UI thread (the GL context lives there), with an asynchronous PBO
readback; PNG/H.264 encoding runs on the renderer's encoder thread.  The UI
stays responsive, shows the progress and can cancel; a cancelled or failed
recording leaves no partial file.  The player's own clock is not touched.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from imgui_bundle import imgui

from ...render.png import save_readback_png
from .. import state as ui_state
from .base import Panel
from .files import FileField

FRAME_BUDGET_S = 0.012     # rendering time per UI frame spent on a recording


class Recording:
    """An MP4 being rendered: ``step()`` once per UI frame until ``done``."""

    def __init__(self, app, path: Path, size, fps: float, follow: bool):
        from ...render import RenderTarget
        from ...render.encode import EncoderThread, Mp4Writer
        from ...render.readback import AsyncReadback
        self.app, self.path, self.size, self.fps = app, Path(path), tuple(size), float(fps)
        s = app.session
        self.total = max(1, int(round(s.duration * fps)) + 1)
        self.index = 0
        self.done = False
        self.finishing = False
        self.error = None
        self.camera = _copy_camera(app.camera.camera)
        self.follow = follow
        self._offset = None
        self.target = RenderTarget(app.ctx, self.size, samples=4, aa="auto")
        self.readback = AsyncReadback(app.ctx, self.size)
        self.encoder = EncoderThread([Mp4Writer(self.path, self.size, self.fps)], self.size)
        self.t0 = time.perf_counter()

    @property
    def progress(self) -> float:
        return self.index / self.total

    def step(self) -> None:
        if self.done or self.finishing:
            return
        app, s = self.app, self.app.session
        handles = app.panels["viewport"].handles
        t_end = time.perf_counter() + FRAME_BUDGET_S
        try:
            while self.index < self.total and time.perf_counter() < t_end:
                f = ui_state.render_frame_at(s, handles, self.index / self.fps)
                cam = self.camera
                if self.follow and f.follow is not None:
                    if self._offset is None:
                        self._offset = (cam.target - np.asarray(f.follow)) * np.array([1.0, 0.0, 1.0])
                    cam.target = np.asarray(f.follow) * np.array([1.0, 0.0, 1.0]) + self._offset + \
                        cam.target * np.array([0.0, 1.0, 0.0])
                app.renderer.draw(f, cam, self.target)
                for i, data in self.readback.push(self.target.resolve(), self.index):
                    self.encoder.put(i, data)
                self.index += 1
            if self.index >= self.total and not self.finishing:
                for i, data in self.readback.drain():
                    self.encoder.put(i, data)
                self.finishing = True
                self.readback.release()
                self.target.release()
                # The last queued frames are encoded off the UI thread.
                app.jobs.submit(f"finish {self.path.name}", lambda job: self.encoder.close(),
                                on_done=lambda _: self._finished(None), on_error=self._finished)
        except Exception as e:  # noqa: BLE001 - reported in the UI
            self.error = e
            self.cancel()

    def _finished(self, error) -> None:
        self.error = error
        self.done = True

    def cancel(self) -> None:
        if not self.done and not self.finishing:
            self.encoder.abort()
            self.readback.release()
            self.target.release()
            self.done = True


def _copy_camera(c):
    from dataclasses import replace
    return replace(c, target=c.target.copy())


class CapturePanel(Panel):
    title = "Capture"

    def __init__(self, app):
        super().__init__(app)
        self.shot = FileField(app, "screenshot", "PNG images (*.png)", ["*.png"])
        self.shot.path = "morphplayer.png"
        self.video = FileField(app, "video", "MP4 video (*.mp4)", ["*.mp4"])
        self.video.path = "morphplayer.mp4"
        self.whole_window = False
        self.size = [1280, 720]
        self.fps = 30.0
        self.follow = True
        self.recording: Recording | None = None
        self.last_output: Path | None = None

    def draw(self) -> None:
        if self.recording is not None:
            self.recording.step()
            if self.recording.done:
                r, self.recording = self.recording, None
                if r.error is not None:
                    self.app.report(r.error, "record")
                else:
                    self.last_output = r.path
                    self.app.info(f"wrote {r.path} ({r.total} frames, {time.perf_counter() - r.t0:.1f} s)")
        if self.begin():
            self._draw()
        imgui.end()

    def _draw(self) -> None:
        s = self.session
        imgui.text_disabled("Screenshot")
        _, self.whole_window = imgui.checkbox("whole window (else the 3D view)", self.whole_window)
        self.shot.draw(save=self.screenshot)
        imgui.separator()
        imgui.text_disabled("Video of the clip, as the 3D view shows it")
        imgui.set_next_item_width(140 * self.app.scale)
        _, self.size = imgui.input_int2("size", self.size)
        imgui.same_line()
        imgui.set_next_item_width(70 * self.app.scale)
        _, self.fps = imgui.input_float("fps", self.fps, 0, 0, "%.0f")
        _, self.follow = imgui.checkbox("camera follows the root", self.follow)
        if self.recording is None:
            imgui.begin_disabled(s is None)
            self.video.draw(save=self.record)
            imgui.end_disabled()
        else:
            r = self.recording
            imgui.progress_bar(r.progress, imgui.ImVec2(-70 * self.app.scale, 0), f"{r.index}/{r.total}")
            imgui.same_line()
            imgui.begin_disabled(r.finishing)
            if imgui.button("Cancel"):
                self.cancel()
            imgui.end_disabled()
        if self.last_output is not None:
            imgui.text_disabled(f"last: {self.last_output}")

    # ---------------------------------------------------------------- actions
    def screenshot(self, path) -> bool:
        """Save the 3D view (or the whole window) as PNG; the file is written in the background."""
        path = Path(path)
        if path.suffix.lower() != ".png":
            self.app.report(f"{path}: a screenshot is a .png file")
            return False
        if self.whole_window:
            self.app.want_window_screenshot = path     # taken after the frame is drawn
            return True
        view = self.app.panels["viewport"]
        if view.target is None:
            self.app.report("screenshot: nothing drawn yet")
            return False
        fbo = view.target.resolve()
        data, size = fbo.read(components=3, alignment=1), view.target.size
        self.app.jobs.submit(f"save {path.name}", lambda job: save_readback_png(path, data, size),
                             on_done=lambda p: self._saved(p), on_error=lambda e: self.app.report(e, "screenshot"))
        return True

    def _saved(self, p) -> None:
        self.last_output = Path(p)
        self.app.info(f"wrote {p}")

    def record(self, path) -> bool:
        from ...render.target import check_size
        path = Path(path)
        if self.session is None:
            self.app.report("record: open a scene first")
            return False
        if path.suffix.lower() != ".mp4":
            self.app.report(f"{path}: a video is written as .mp4")
            return False
        if not (np.isfinite(self.fps) and 1 <= self.fps <= 240):
            self.app.report(f"record: {self.fps:g} fps is outside 1 .. 240")
            return False
        ok, _ = self.app.guarded("record", check_size, int(self.size[0]), int(self.size[1]), self.app.ctx, "size")
        if not ok:
            return False
        ok, rec = self.app.guarded("record", Recording, self.app, path, (int(self.size[0]), int(self.size[1])),
                                   self.fps, self.follow)
        if ok:
            self.recording = rec
        return ok

    def cancel(self) -> None:
        if self.recording is not None and not self.recording.finishing:
            self.recording.cancel()
            self.recording = None
            self.app.info("recording cancelled")

    def release(self) -> None:
        if self.recording is not None:
            self.recording.cancel()
            self.recording = None
