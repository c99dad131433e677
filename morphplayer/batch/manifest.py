"""The batch manifest: ``OUT/manifest.jsonl``, one JSON record per finished task.

A record is what :func:`~.worker.run_task` returned (``id``, ``key``,
``status``, ``outputs`` with their sizes and SHA-256, ``error``, ``golden``,
``seconds``, ``worker``).  Only the driver writes it, appending one line per
task as it finishes, flushed to the OS at once (a killed driver loses
nothing written) and fsync'd at most every :data:`SYNC_EVERY` seconds (an
fsync per record would cap the driver at ~200 tasks/s; a machine crash
loses at most that last second, whose tasks simply run again).  A line cut short by the kill is dropped
when the next run opens the manifest, which first rewrites it atomically
with the last record of each task (so appends never follow a torn line).

A task is *done* when its last record has the task's key (same input
contents and options) and every output it lists is there with its size;
a failure with the same key counts as done too (the same input fails the
same way) unless the run retries failures.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..errors import atomic_write

__all__ = ["Manifest", "MANIFEST"]

MANIFEST = "manifest.jsonl"
SYNC_EVERY = 1.0   # seconds between fsyncs of the manifest


class Manifest:
    """Records of ``folder/manifest.jsonl`` (see module docstring)."""

    def __init__(self, folder):
        self.folder = Path(folder)
        self.path = self.folder / MANIFEST
        self.records: dict = {}
        self.dropped = 0      # unreadable lines found (a torn last line after a kill)
        if self.path.exists():
            with open(self.path, encoding="utf-8", errors="replace") as f:
                for line in f:
                    try:
                        rec = json.loads(line)
                        self.records[rec["id"]] = rec
                    except (ValueError, KeyError, TypeError):
                        self.dropped += 1
            self._rewrite()
        self._f = None
        self._synced = 0.0

    def _rewrite(self) -> None:
        with atomic_write(self.path, "w") as f:
            for rec in self.records.values():
                f.write(json.dumps(rec, sort_keys=True) + "\n")

    def done(self, task, retry_failed: bool = False) -> dict | None:
        """The record that makes ``task`` done, or None (see module docstring)."""
        rec = self.records.get(task.id)
        if rec is None or rec.get("key") != task.key:
            return None
        if rec.get("status") == "failed":
            return None if retry_failed else rec
        folder = Path(task.folder)
        for o in rec.get("outputs", []):
            p = folder / o["path"]
            try:
                if p.stat().st_size != o["bytes"]:
                    return None
            except OSError:
                return None
        return rec

    def append(self, rec: dict) -> None:
        """Record a finished task (see the module docstring on durability)."""
        if self._f is None:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._f = open(self.path, "a", encoding="utf-8")
        self._f.write(json.dumps(rec, sort_keys=True) + "\n")
        self._f.flush()
        now = time.monotonic()
        if now - self._synced >= SYNC_EVERY:
            os.fsync(self._f.fileno())
            self._synced = now
        self.records[rec["id"]] = rec

    def close(self) -> None:
        if self._f is not None:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()
            self._f = None
