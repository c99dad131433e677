"""Where captured frames go: PNG sequences, MP4, a contact sheet, golden
checks; and the background thread that feeds them.

Every sink takes ``write(index, image)`` with ``image (H, W, 3)`` uint8,
top row first, then ``close()`` (finish, make outputs visible) or
``abort()`` (leave no partial output).  Encoding runs on an
:class:`EncoderThread` so PNG compression and the ffmpeg pipe overlap the
rendering of the next frames (zlib and pipe writes release the GIL).
"""
from __future__ import annotations

import contextlib
import os
import queue
import re
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import (InputError, atomic_write, check_output_path, clean_orphans, output_error, output_folder,
                      temp_name)
from . import golden as gold
from .png import encode_png

PNG_PATTERN = "frame_{:05d}.png"
PNG_COMPRESS_LEVEL = 1   # zlib level: 640x360 frames in ~3.5 ms (render/png.py)


class PngSequence:
    """``DIR/frame_00000.png`` ...; each file written atomically.  A failed
    run (full disk, an error, Ctrl-C) removes the frames it wrote, and the
    folder when it made it, so nothing of a failed run is left behind."""

    def __init__(self, folder, compress_level: int = PNG_COMPRESS_LEVEL):
        self.folder = Path(folder)
        self._made = not self.folder.exists()
        output_folder(self.folder)
        self.compress_level = compress_level
        self._written: list[Path] = []

    def path(self, index: int) -> Path:
        return self.folder / PNG_PATTERN.format(index)

    def write(self, index: int, image: np.ndarray) -> None:
        data = encode_png(image, self.compress_level)
        p = self.path(index)
        with atomic_write(p) as f:
            f.write(data)
        self._written.append(p)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        for p in self._written:
            with contextlib.suppress(OSError):
                p.unlink()
        self._written.clear()
        if self._made:
            with contextlib.suppress(OSError):
                self.folder.rmdir()   # only when empty: other files there stay


class Mp4Writer:
    """H.264 MP4 through imageio-ffmpeg's bundled ffmpeg, written to a
    temporary file in the same folder and renamed when complete.

    ffmpeg runs as our own child so its exit status is checked: a write error
    (full disk: the closing ``moov`` index is never written), a failed exit or
    a file without its index fails the run with one line naming the output and
    leaves nothing under the final name.  The index goes first
    (``+faststart``: playable while it downloads); colours are converted with
    and tagged as BT.709, limited range (what players assume for HD video), so
    a player shows the rendered RGB.  ``note``: a line to show when the size
    was odd and padded by a pixel (4:2:0 needs even sizes), else None.
    """

    @staticmethod
    def check_available(path) -> None:
        try:
            import imageio_ffmpeg
            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            raise InputError(path, "writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                                   "or give a folder to write PNG frames") from None

    def __init__(self, path, size: tuple[int, int], fps: float, quality: int = 8):
        self.check_available(path)
        import subprocess
        import tempfile
        from fractions import Fraction
        import imageio_ffmpeg
        self.path = check_output_path(path)
        output_folder(self.path.parent, self.path)
        clean_orphans(self.path.parent)
        self.tmp = self.path.with_name(f"{temp_name(self.path)}ffmpeg.tmp")
        w, h = size
        even = (w + w % 2, h + h % 2)
        self.note = (f"{w}x{h} has an odd side; the MP4 is padded to {even[0]}x{even[1]} "
                     f"(H.264 4:2:0 needs even sizes)") if even != (w, h) else None
        crf = int((1 - quality / 10.0) * 51)   # imageio's mapping of quality 0..10
        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-nostdin", "-hide_banner", "-loglevel", "error",
               "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{w}x{h}", "-pix_fmt", "rgb24",
               "-r", str(Fraction(fps).limit_denominator()), "-i", "-", "-an",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2,scale=out_color_matrix=bt709:out_range=tv,format=yuv420p,"
               "setparams=colorspace=bt709:color_primaries=bt709:color_trc=bt709:range=tv",
               "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", str(crf),
               "-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "bt709", "-color_range", "tv",
               "-movflags", "+faststart", "-f", "mp4", str(self.tmp)]
        self._log = tempfile.TemporaryFile()   # ffmpeg's stderr: a file never fills like a pipe
        try:
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                          stderr=self._log)
        except OSError as e:
            self._log.close()
            raise InputError(self.path, f"cannot start ffmpeg: {e.strerror or e}") from None
        self._open = True

    def _why(self) -> str:
        self._log.seek(0)
        lines = [ln.strip() for ln in self._log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        if not lines:
            return f"ffmpeg exited with status {self._proc.returncode}"
        return re.sub(r"^(\[[^\]]*\]\s*)+", "", lines[-1])  # drop "[out#0/mp4 @ 0x...]"

    def _fail(self, why: str):
        self.abort()
        raise InputError(self.path, f"cannot write the MP4: {why}")

    def write(self, index: int, image: np.ndarray) -> None:
        try:
            self._proc.stdin.write(np.ascontiguousarray(image).data)
        except OSError:   # BrokenPipe: ffmpeg died (full disk, bad size); say why
            self._proc.wait()
            self._fail(self._why())

    def close(self) -> None:
        """Finish the file under its temporary name and check it (see :meth:`commit`)."""
        if not self._open:
            return
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        rc = self._proc.wait()
        if rc != 0:
            self._fail(self._why())
        why = mp4_problem(self.tmp)
        if why:
            self._fail(why)

    def commit(self) -> None:
        """Rename the checked file onto its final name."""
        if self._open:
            self._open = False
            self._log.close()
            try:
                os.replace(self.tmp, self.path)
            except OSError as e:
                self.abort()
                raise output_error(self.path, e) from None

    def abort(self) -> None:
        if self._open:
            self._open = False
            if self._proc.poll() is None:
                self._proc.kill()
            self._proc.wait()
            with contextlib.suppress(OSError):
                self._proc.stdin.close()
            self._log.close()
        with contextlib.suppress(OSError):
            self.tmp.unlink()


def mp4_problem(path) -> str | None:
    """Why the MP4 file at ``path`` is not complete (no ``moov`` index, a box
    running past the end), or None when its top-level boxes are whole."""
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            pos, kinds = 0, []
            while pos < size:
                head = f.read(8)
                if len(head) < 8:
                    return f"truncated at byte {pos}"
                n, kind = int.from_bytes(head[:4], "big"), head[4:]
                if n == 1:
                    n = int.from_bytes(f.read(8), "big")
                elif n == 0:
                    n = size - pos
                if n < 8 or pos + n > size:
                    return f"box {kind!r} at byte {pos} runs past the end ({size} bytes)"
                kinds.append(kind)
                pos += n
                f.seek(pos)
    except OSError as e:
        return f"cannot read it back: {e.strerror or e}"
    if b"moov" not in kinds:
        return "the file has no moov index (not finished)"
    return None


class ContactSheet:
    """A grid of evenly spaced frames (``count`` of ``total``), labelled, or
    of the frame ``indices`` given (e.g. spread over a morph's window)."""

    def __init__(self, path, total: int, count: int = 12, columns: int = 4, thumb_width: int = 320,
                 indices=None):
        self.path = Path(path)
        n = max(1, min(count, total))
        if indices is not None:
            self.indices = sorted({int(i) for i in indices if 0 <= int(i) < total}) or [0]
        else:
            self.indices = sorted(set(np.linspace(0, total - 1, n).round().astype(int).tolist()))
        self.columns = min(columns, len(self.indices))
        self.thumb_width = thumb_width
        self.thumbs: dict[int, object] = {}

    def write(self, index: int, image: np.ndarray) -> None:
        if index not in self.indices:
            return
        from PIL import Image
        im = Image.fromarray(image)
        w = min(self.thumb_width, im.width)
        self.thumbs[index] = im.resize((w, max(1, round(im.height * w / im.width))), Image.LANCZOS)

    def close(self) -> None:
        if not self.thumbs:
            return
        from PIL import Image, ImageDraw
        items = [self.thumbs[i] for i in self.indices if i in self.thumbs]
        tw, th = items[0].size
        cols = self.columns
        rows = (len(items) + cols - 1) // cols
        pad = 4
        sheet = Image.new("RGB", (cols * (tw + pad) + pad, rows * (th + pad) + pad), (24, 26, 30))
        draw = ImageDraw.Draw(sheet)
        for k, (i, im) in enumerate(zip([i for i in self.indices if i in self.thumbs], items)):
            x, y = pad + (k % cols) * (tw + pad), pad + (k // cols) * (th + pad)
            sheet.paste(im, (x, y))
            draw.rectangle([x + 2, y + 2, x + 58, y + 15], fill=(0, 0, 0))
            draw.text((x + 5, y + 3), f"#{i}", fill=(255, 255, 255))
        import io
        buf = io.BytesIO()
        sheet.save(buf, "PNG", compress_level=6)
        self._data = buf.getvalue()

    def commit(self) -> None:
        data, self._data = getattr(self, "_data", None), None
        if data is not None:
            with atomic_write(self.path) as f:
                f.write(data)
            self._committed = True

    def abort(self) -> None:
        self.thumbs.clear()
        self._data = None
        if getattr(self, "_committed", False):   # a later sink failed: take the sheet back
            self._committed = False
            with contextlib.suppress(OSError):
                self.path.unlink()


class GoldenCheck:
    """Compare each frame with ``golden/frame_NNNNN.png``; write a diff image
    (``diff/frame_NNNNN.png``) for each mismatch."""

    def __init__(self, golden_dir, diff_dir, tol: gold.Tolerance = gold.DEFAULT_TOLERANCE):
        self.golden_dir = Path(golden_dir)
        if not self.golden_dir.is_dir():
            raise InputError(self.golden_dir, "golden folder not found")
        self.diff_dir = Path(diff_dir)
        self.tol = tol
        self.failures: list[tuple[int, str]] = []
        self.checked = 0

    def write(self, index: int, image: np.ndarray) -> None:
        p = self.golden_dir / PNG_PATTERN.format(index)
        self.checked += 1
        if not p.exists():
            self.failures.append((index, f"no golden image {p.name}"))
            return
        expected = gold.load_png(p)
        c = gold.compare_images(image, expected, self.tol)
        if not c.ok:
            self.failures.append((index, c.message))
            gold.save_png(self.diff_dir / PNG_PATTERN.format(index), gold.diff_image(image, expected), 1)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


class EncoderThread:
    """Runs sinks on a background thread, fed through a bounded queue.

    The queue bound gives back-pressure: if encoding is slower than
    rendering, ``put`` waits instead of piling frames up in memory.  The first
    exception in a sink stops the thread and is re-raised by ``put``/``close``.
    """

    def __init__(self, sinks: list, size: tuple[int, int], maxsize: int = 6, components: int = 4):
        self.sinks = sinks
        self.size = size
        self.components = components
        self.seconds = 0.0       # time spent encoding (all sinks)
        self._q: queue.Queue = queue.Queue(maxsize=maxsize)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="morphplayer-encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        w, h = self.size
        while True:
            item = self._q.get()
            if item is None:
                return
            if self._error is not None:
                continue   # drain without work after a failure
            index, data = item
            t0 = time.perf_counter()
            try:
                # Rows arrive bottom-up (OpenGL), RGBA: one copy flips them
                # top-down and drops alpha.
                img = np.frombuffer(data, np.uint8).reshape(h, w, self.components)[::-1, :, :3]
                img = np.ascontiguousarray(img)
                for s in self.sinks:
                    s.write(index, img)
            except BaseException as e:  # re-raised on the caller's thread
                self._error = e
            self.seconds += time.perf_counter() - t0

    def put(self, index: int, data: bytes) -> None:
        if self._error is not None:
            raise self._error
        self._q.put((index, data))

    def close(self) -> None:
        """Finish queued frames, then close the sinks (abort them on error)."""
        self._q.put(None)
        self._thread.join()
        if self._error is not None:
            self.abort()
            raise self._error
        # Two phases, so one failing sink leaves no other's output: finish
        # everything under temporary names, then rename (commit).  The
        # contact sheet is written in its commit, before the video's rename.
        try:
            for s in self.sinks:
                s.close()
            for s in sorted(self.sinks, key=lambda s: isinstance(s, Mp4Writer)):
                if hasattr(s, "commit"):
                    s.commit()
        except BaseException:
            for s in self.sinks:
                s.abort()
            raise

    def abort(self) -> None:
        if self._thread.is_alive():
            self._error = self._error or KeyboardInterrupt()
            self._q.put(None)
            self._thread.join()
        for s in self.sinks:
            s.abort()
