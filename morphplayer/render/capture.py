"""Headless capture: frames -> render -> asynchronous readback -> encoders.

The loop, per frame: evaluate (the frame source: ``clip_frames`` or a
Session), upload the poses, draw, resolve MSAA, start an asynchronous
readback; bytes of an earlier frame that are ready go to the encoder thread.
Nothing in the loop waits for the frame it just drew.

``render_scene`` is what ``morphplayer render`` runs.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.motion import nominal_rate
from ..errors import InputError
from .encode import ContactSheet, EncoderThread, GoldenCheck, Mp4Writer, PngSequence
from .readback import AsyncReadback
from .renderer import Renderer
from .target import RenderTarget, check_size

EVAL_CHUNK = 32   # frames evaluated per vectorised call


@dataclass
class CaptureStats:
    """Seconds spent per stage (on the render thread, except ``encode``)."""
    frames: int = 0
    evaluate: float = 0.0
    upload: float = 0.0
    draw: float = 0.0
    readback: float = 0.0
    encode: float = 0.0       # on the encoder thread, overlapping the others
    wall: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def fps(self) -> float:
        return self.frames / self.wall if self.wall > 0 else float("inf")

    def summary(self) -> str:
        n = max(self.frames, 1)
        ms = lambda s: f"{1000 * s / n:.2f}"
        return (f"{self.frames} frames in {self.wall:.2f} s ({self.fps:.1f} fps); per frame ms: "
                f"evaluate {ms(self.evaluate)}, upload {ms(self.upload)}, draw {ms(self.draw)}, "
                f"readback {ms(self.readback)}, encode {ms(self.encode)} (background)")


class Progress:
    """A one-line progress bar on stderr (redrawn at most 10 times a second;
    only the final line when stderr is not a terminal)."""

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.stream, self.enabled = total, stream or sys.stderr, enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._last = 0.0

    def update(self, done: int) -> None:
        if not (self.enabled and self.tty):
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and done < self.total:
            return
        self._last = now
        self._draw(done, now)

    def _draw(self, done, now):
        width = 30
        k = int(width * done / max(self.total, 1))
        fps = done / max(now - self.t0, 1e-9)
        end = "\n" if done >= self.total else ""
        self.stream.write(f"\r[{'#' * k}{'.' * (width - k)}] {done}/{self.total} frames {fps:6.1f} fps{end}")
        self.stream.flush()

    def finish(self, done: int) -> None:
        if self.enabled and (not self.tty or done < self.total):
            now = time.perf_counter()
            self.stream.write(f"{done}/{self.total} frames, {done / max(now - self.t0, 1e-9):.1f} fps\n")
            self.stream.flush()
        elif self.enabled and self.tty and done >= self.total and self._last == 0.0:
            self._draw(done, time.perf_counter())


def capture(renderer: Renderer, frame_chunks, camera_for, target: RenderTarget, encoder,
            total: int, progress: Progress | None = None, readback_depth: int = 3) -> CaptureStats:
    """Draw every frame of ``frame_chunks`` (an iterable of lists of Frames,
    evaluated lazily) and hand the images to ``encoder`` (``put(index,
    bytes)``).  ``camera_for(frame) -> Camera``."""
    st = CaptureStats()
    rb = AsyncReadback(renderer.ctx, target.size, depth=readback_depth)
    t_start = time.perf_counter()
    index = 0
    try:
        it = iter(frame_chunks)
        while True:
            t0 = time.perf_counter()
            chunk = next(it, None)
            st.evaluate += time.perf_counter() - t0
            if chunk is None:
                break
            for frame in chunk:
                t0 = time.perf_counter()
                drawn = renderer.upload(frame)
                t1 = time.perf_counter()
                renderer.draw(frame, camera_for(frame), target, uploaded=drawn)
                fbo = target.resolve()
                t2 = time.perf_counter()
                ready = rb.push(fbo, index)
                for i, data in ready:
                    encoder.put(i, data)
                t3 = time.perf_counter()
                st.upload += t1 - t0
                st.draw += t2 - t1
                st.readback += t3 - t2
                index += 1
                if progress:
                    progress.update(index)
        t0 = time.perf_counter()
        for i, data in rb.drain():
            encoder.put(i, data)
        st.readback += time.perf_counter() - t0
    finally:
        rb.release()
    st.frames = index
    st.wall = time.perf_counter() - t_start
    return st


def chunked(frame_fn, times: np.ndarray, chunk: int = EVAL_CHUNK):
    """Lazily evaluate ``frame_fn(times[k:k+chunk])`` (vectorised per chunk)."""
    for k in range(0, len(times), chunk):
        yield frame_fn(times[k:k + chunk])


@dataclass
class RenderResult:
    stats: CaptureStats
    outputs: list
    golden_failures: list      # (frame index, message)
    diff_dir: Path | None = None


def render_scene(scene, out, size=(640, 360), frames: int | None = None, fps: float | None = None,
                 golden=None, samples: int = 4, progress: bool = True, contact_sheet: bool = True,
                 ctx=None, frame_fn=None, aa: str = "auto", skinning: str = "linear",
                 duration: float | None = None, sheet_times=None, meta_mesh=None) -> RenderResult:
    """Render ``scene`` to ``out``: a single-clip session (the player's
    ``ClipSession``, its frames from :func:`~morphplayer.render.scene.clip_frames`),
    or a placed scene with the ``frame_fn`` of the session it shows;
    a folder of PNGs, or a ``.mp4`` file; plus a contact sheet
    (``DIR/contact_sheet.png`` or ``OUT.contact.png``); ``golden``: a folder
    of ``frame_NNNNN.png`` to compare with (diffs go to ``DIR/diff/`` or
    ``OUT.diff/``).

    ``aa``: antialiasing, see :class:`~morphplayer.render.target.RenderTarget`
    (``"auto"``: MSAA with ``samples`` on a GPU, FXAA on llvmpipe);
    ``skinning``: ``"linear"`` or ``"dual_quaternion"``.

    ``frame_fn(times) -> [Frame]`` defaults to
    :func:`~morphplayer.render.scene.clip_frames` of ``scene``, with
    ``CharacterDraw.handle`` the scene's character key; a Session plugs in
    here (:func:`morphplayer.render.session_frames.session_frame_fn`), with
    ``duration`` its timeline length; ``sheet_times``: the times (seconds) the
    contact sheet shows (default: evenly spaced); ``meta_mesh``: a surface
    :class:`~morphplayer.core.meta_mesh.MetaMesh` drawn under the key
    ``"ab"`` (:data:`~morphplayer.render.session_frames.META_KEY`).  Bad input raises
    InputError before any output exists."""
    from .scene import bind_handles, clip_frames, scene_camera
    from .context import create_headless_context
    check_size(*size)
    # A glTF clip's fitted rate (29.65 for Fox's Walk) captures at the rate it
    # was read at, so videos come out at 30 fps.
    fps = float(fps or nominal_rate(scene.fps))
    if not (np.isfinite(fps) and 0 < fps <= 1000):
        raise InputError("--fps", f"frame rate {fps:g} is outside 0 .. 1000")
    duration = scene.duration if duration is None else float(duration)
    n = int(frames if frames is not None else max(1, int(round(duration * fps)) + 1))
    if not 1 <= n <= 1_000_000:
        raise InputError("--frames", f"frame count {n} is outside 1 .. 1000000")
    out = Path(out)
    is_mp4 = out.suffix.lower() == ".mp4"
    if out.exists() and (out.is_dir() == is_mp4):
        raise InputError(out, "exists and is a " + ("folder" if out.is_dir() else "file"))
    if golden is not None and not Path(golden).is_dir():
        raise InputError(golden, "golden folder not found")
    if is_mp4:
        Mp4Writer.check_available(out)

    own_ctx = ctx is None
    ctx = ctx or create_headless_context()
    renderer = target = encoder = None
    sinks = []
    try:
        check_size(*size, ctx=ctx)
        renderer = Renderer(ctx)
        target = RenderTarget(ctx, size, samples, aa)
        handles = {c.key: renderer.add_character(c.mesh, skinning) for c in scene.characters
                   if c.mesh is not None}
        if meta_mesh is not None:
            handles["ab"] = renderer.add_meta_mesh(meta_mesh)
        base_fn = frame_fn or (lambda t: clip_frames(scene, t))
        fn = lambda t: [bind_handles(f, handles) for f in base_fn(t)]
        rig = scene_camera(scene, target.aspect,
                           None if frame_fn is None else base_fn(np.linspace(0.0, duration, 13)))
        camera_for = lambda f: rig.at(f.follow)

        if is_mp4:
            sheet_path, diff_dir = out.with_suffix(".contact.png"), out.with_suffix(".diff")
        else:
            sheet_path, diff_dir = out / "contact_sheet.png", out / "diff"
        checker = GoldenCheck(golden, diff_dir) if golden is not None else None
        sinks.append(Mp4Writer(out, size, fps) if is_mp4 else PngSequence(out))
        if getattr(sinks[-1], "note", None):
            import warnings
            warnings.warn(sinks[-1].note, stacklevel=2)
        outputs = [out]
        if checker is not None:
            sinks.append(checker)
        if contact_sheet:
            picks = None if sheet_times is None else [round(t * fps) for t in sheet_times]
            sinks.append(ContactSheet(sheet_path, n, indices=picks))
            outputs.append(sheet_path)
        encoder = EncoderThread(sinks, size)
        prog = Progress(n, enabled=progress)
        stats = capture(renderer, chunked(fn, np.arange(n) / fps), camera_for, target, encoder, n, prog)
        encoder.close()
        stats.encode = encoder.seconds
        prog.finish(stats.frames)
        return RenderResult(stats, outputs, checker.failures if checker else [],
                            diff_dir if checker and checker.failures else None)
    except BaseException:
        # Leave no partial MP4 (each PNG is complete on its own, so those stay).
        if encoder is not None:
            encoder.abort()
        else:
            for s in sinks:
                s.abort()
        raise
    finally:
        if target is not None:
            target.release()
        if renderer is not None:
            renderer.release()
        if own_ctx:
            ctx.release()
