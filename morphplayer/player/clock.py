"""Playback clock intents shared by every session (morph or single-clip preview).

A mixin: the class provides ``duration`` and ``fps`` (attributes or
properties); the clock holds ``time`` (timeline seconds, ``0..duration``),
``playing``, ``speed`` and ``loop``, and moves only through these intents.
"""
from __future__ import annotations

import numpy as np


class Clock:
    def _init_clock(self) -> None:
        self.time = 0.0
        self.playing = False
        self.speed = 1.0
        self.loop = True

    def play(self):
        if not self.loop and self.time >= self.duration:
            self.time = 0.0
        self.playing = True

    def pause(self):
        self.playing = False

    def seek(self, t: float):
        self.time = float(min(max(float(t), 0.0), self.duration))

    def step(self, frames: int = 1):
        """Pause and move by whole frames (at ``fps``)."""
        self.playing = False
        k = round(self.time * self.fps) + int(frames)
        self.seek(k / self.fps)

    def set_speed(self, speed: float):
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, not {speed!r}")
        self.speed = float(speed)

    def set_loop(self, loop: bool):
        self.loop = bool(loop)

    def advance(self, dt: float):
        """Move the clock by ``dt`` wall seconds (times speed) if playing."""
        if not self.playing:
            return
        t = self.time + float(dt) * self.speed
        d = self.duration
        if t > d:
            if self.loop and d > 0:
                t = t % d
            else:
                t, self.playing = d, False
        self.time = t
