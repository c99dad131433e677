"""The player UI drawn into an offscreen EGL framebuffer: for tests, CI
screenshots and machines without a display.  Same :class:`App`, same
frame code as the window; only the framebuffer differs.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..render.context import create_headless_context
from ..render.png import save_readback_png
from .app import App


class OffscreenUI:
    """An App drawing into a ``size`` (display units) x ``scale`` framebuffer.

        ui = OffscreenUI((1280, 720))
        ui.app.open_scene("assets/demo.scene.json")
        ui.step(10)                 # ten frames of 1/60 s
        img = ui.image()            # (H, W, 3) uint8, top row first
        ui.close()
    """

    def __init__(self, size=(1280, 720), *, scale: float = 1.0, ctx=None, autosave: float | None = None):
        self.own_ctx = ctx is None
        self.ctx = ctx or create_headless_context()
        self.size = (int(size[0]), int(size[1]))
        self.scale = float(scale)
        self.pixels = (int(round(self.size[0] * scale)), int(round(self.size[1] * scale)))
        self._tex = self.ctx.texture(self.pixels, 4)
        self.fbo = self.ctx.framebuffer([self._tex])
        self.app = App(self.ctx, scale=scale, autosave=autosave)

    def step(self, frames: int = 1, dt: float = 1.0 / 60.0) -> None:
        for _ in range(int(frames)):
            self.app.frame(self.fbo, self.size, dt, (self.scale, self.scale), pixels=self.pixels)

    def image(self) -> np.ndarray:
        """The last frame, ``(H, W, 3)`` uint8, top row first."""
        data = self.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(self.pixels[1], self.pixels[0], 3)[::-1].copy()

    def screenshot(self, path) -> Path:
        return save_readback_png(path, self.fbo.read(components=3, alignment=1), self.pixels)

    def close(self) -> None:
        self.app.close()
        self.fbo.release()
        self._tex.release()
        if self.own_ctx:
            self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

