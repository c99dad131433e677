"""Where captured frames go: PNG sequences, MP4, a contact sheet, golden
checks; and the background thread that feeds them.

Every sink takes ``write(index, image)`` with ``image (H, W, 3)`` uint8,
top row first, then ``close()`` (finish, make outputs visible) or
``abort()`` (leave no partial output).  Encoding runs on an
:class:`EncoderThread` so PNG compression and the ffmpeg pipe overlap the
rendering of the next frames (zlib and pipe writes release the GIL).
"""
from __future__ import annotations

import os
import queue
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import InputError, atomic_write, output_folder
from . import golden as gold
from .png import encode_png

PNG_PATTERN = "frame_{:05d}.png"
PNG_COMPRESS_LEVEL = 1   # zlib level: 640x360 frames in ~3.5 ms (render/png.py)


class PngSequence:
    """``DIR/frame_00000.png`` ...; each file written atomically."""

    def __init__(self, folder, compress_level: int = PNG_COMPRESS_LEVEL):
        self.folder = Path(folder)
        output_folder(self.folder)
        self.compress_level = compress_level

    def path(self, index: int) -> Path:
        return self.folder / PNG_PATTERN.format(index)

    def write(self, index: int, image: np.ndarray) -> None:
        data = encode_png(image, self.compress_level)
        with atomic_write(self.path(index)) as f:
            f.write(data)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass  # finished frames stay: each is complete, and a re-run overwrites them


class Mp4Writer:
    """H.264 MP4 through imageio-ffmpeg's bundled ffmpeg, written to a
    temporary file in the same folder and renamed when complete."""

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
        import imageio_ffmpeg
        self.path = Path(path)
        output_folder(self.path.parent, self.path)
        self.tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        # yuv420p (what players expect) needs even sizes: pad by one pixel if odd.
        self._gen = imageio_ffmpeg.write_frames(
            str(self.tmp), size, fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
            quality=quality, macro_block_size=1, ffmpeg_log_level="error",
            output_params=["-f", "mp4", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        self._gen.send(None)
        self._open = True

    def write(self, index: int, image: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(image))

    def close(self) -> None:
        if self._open:
            self._open = False
            self._gen.close()
            os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if self._open:
            self._open = False
            try:
                self._gen.close()
            except Exception:
                pass
        if self.tmp.exists():
            self.tmp.unlink()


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
        with atomic_write(self.path) as f:
            sheet.save(f, "PNG", compress_level=6)

    def abort(self) -> None:
        self.thumbs.clear()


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
        for s in self.sinks:
            s.close()

    def abort(self) -> None:
        if self._thread.is_alive():
            self._error = self._error or KeyboardInterrupt()
            self._q.put(None)
            self._thread.join()
        for s in self.sinks:
            s.abort()
