"""Asynchronous framebuffer readback through a ring of pixel buffer objects.

``glReadPixels`` into a PBO returns without waiting for the GPU; the bytes
are fetched (mapped) only ``depth - 1`` frames later, by which time the GPU
has finished them, so the render loop never waits for its own frame.  With
llvmpipe the "GPU" is a pool of CPU threads, and the ring still lets them
rasterise frame N while Python prepares frame N+1.
"""
from __future__ import annotations

from collections import deque

import moderngl


class AsyncReadback:
    """Ring of ``depth`` PBOs for images of ``size`` (RGBA by default: Mesa
    copies RGBA without a per-pixel conversion, 3x faster than RGB at 720p;
    the encoder drops alpha on its own thread).

    ``push(fbo, tag)`` starts reading ``fbo`` and returns the ``(tag, bytes)``
    pairs that became ready (at most one once the ring is full); ``drain()``
    returns the rest, in order.  Bytes are bottom-up rows (OpenGL's order).
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], depth: int = 3, components: int = 4):
        self.ctx = ctx
        self.size = size
        self.components = components
        nbytes = size[0] * size[1] * components
        self._free = deque(ctx.buffer(reserve=nbytes, dynamic=True) for _ in range(max(1, depth)))
        self._busy: deque = deque()

    def push(self, fbo: moderngl.Framebuffer, tag) -> list:
        ready = []
        if not self._free:
            ready.append(self._pop())
        buf = self._free.popleft()
        fbo.read_into(buf, viewport=(0, 0) + tuple(self.size), components=self.components, alignment=1)
        self._busy.append((tag, buf))
        return ready

    def _pop(self):
        tag, buf = self._busy.popleft()
        data = buf.read()
        self._free.append(buf)
        return tag, data

    def drain(self) -> list:
        out = []
        while self._busy:
            out.append(self._pop())
        return out

    def release(self) -> None:
        for _, b in self._busy:
            b.release()
        for b in self._free:
            b.release()
        self._busy.clear()
        self._free.clear()
