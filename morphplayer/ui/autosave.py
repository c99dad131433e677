"""Autosave: the scene the user is editing, every few seconds and on close.

The autosave goes *beside* the scene, as ``.NAME.autosave.json`` (hidden, so
it is not mistaken for the scene itself; ``morphplayer view`` and ``render``
open it like any scene: its asset paths are relative to the same folder),
and is written atomically (temporary file + rename,
:func:`morphplayer.errors.atomic_write`), so a crash leaves the last good
autosave, never half of one.  An edited map goes beside it as
``.NAME.autosave.map.json``.  Where the scene's folder is not writable (the
built-in demo inside an installed package) there is no autosave: a scene
elsewhere could not name its assets (scene paths stay inside their folder).

The scene is serialised on the UI thread (cheap: a small dict) and written
on a worker thread, so the frame loop never waits on the disk.  Nothing is
written until something changed (:meth:`Autosaver.mark_dirty`).
"""
from __future__ import annotations

import os
import time
from pathlib import Path


def autosave_path(scene_path) -> Path | None:
    """``.NAME.autosave.json`` beside the scene, or None where that folder is read-only."""
    p = Path(scene_path).resolve()
    stem = p.name
    for ext in (".scene.json", ".json"):
        if stem.endswith(ext):
            stem = stem[:-len(ext)]
            break
    if stem.startswith(".") and stem.endswith(".autosave"):
        return p                       # editing an autosave: keep saving into it
    if not os.access(p.parent, os.W_OK):
        return None
    return p.parent / f".{stem}.autosave.json"


class Autosaver:
    def __init__(self, app, scene_path, every: float = 5.0):
        self.app = app
        self.scene_path = Path(scene_path)
        self.path = autosave_path(scene_path)
        self.every = float(every)
        self.dirty = False
        self.saves = 0
        self._last = time.monotonic()
        self._pending = None

    def mark_dirty(self) -> None:
        self.dirty = True

    def tick(self) -> None:
        """Called every frame; starts a background save when due."""
        if self.path is None or not self.dirty or self._pending is not None:
            return
        if time.monotonic() - self._last < self.every:
            return
        self._start()

    def _start(self) -> None:
        from . import scene_save
        if self.path is None:
            return
        ok, files = self.app.guarded("autosave", scene_save.scene_files, self.app, self.path)
        self._last = time.monotonic()
        self.dirty = False              # on failure: reported once; the next edit tries again
        if not ok:
            return
        self._pending = self.app.jobs.submit(
            "autosave", lambda job: scene_save.write_files(files),
            on_done=self._done, on_error=lambda e: self._failed(e))

    def _done(self, _):
        self._pending = None
        self.saves += 1

    def _failed(self, e):
        self._pending = None
        self.app.report(e, "autosave")

    def flush(self) -> None:
        """Save now if anything changed, and wait for it (tests, close)."""
        if self.dirty:
            self._start()
        self.app.jobs.wait()

    def close(self, final: bool = False) -> None:
        if final:
            self.flush()

