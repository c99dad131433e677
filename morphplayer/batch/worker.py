"""What a Dask worker keeps for its life, and the task entry point.

:class:`WorkerState` holds one EGL context (made on the first task that
draws, released when the worker closes) and an LRU of loaded characters
(motion, glTF asset, placement, placed mesh), so a library of clips onto a
cast of characters loads each character once per worker.  It lives in a
Dask worker plugin (:class:`BatchPlugin`), one per worker -- with thread
workers several share a process, each with its own context, which each task
makes current on its own thread (``with ctx:``) since Dask may run a
worker's tasks on different threads over its life.

:func:`run_task` never raises for a task's failure: it returns a result
dict whose ``error`` is the one line the command would print, so one bad
clip fails its own tasks and the batch goes on.
"""
from __future__ import annotations

import os
import socket
import time
from collections import OrderedDict
from pathlib import Path

from ..errors import InputError

__all__ = ["WorkerState", "BatchPlugin", "run_task", "run_tasks", "PLUGIN_NAME"]

PLUGIN_NAME = "morphplayer-batch"


class WorkerState:
    """One worker's GL context and loaded characters (see module docstring).

    ``stats``: ``contexts`` made, character ``loads`` and cache ``hits``."""

    def __init__(self, max_loaded: int = 48):
        self._ctx = None
        self._loaded: OrderedDict = OrderedDict()
        self.max_loaded = max_loaded
        self.stats = {"contexts": 0, "loads": 0, "hits": 0, "context_seconds": 0.0}

    def context(self):
        """The worker's EGL context, made on first use."""
        if self._ctx is None:
            from ..render.context import create_headless_context
            t0 = time.perf_counter()
            self._ctx = create_headless_context()
            self.stats["contexts"] += 1
            self.stats["context_seconds"] += time.perf_counter() - t0
        return self._ctx

    def load(self, spec, units="auto", up="auto"):
        """``(motion, asset, placement, mesh)`` of a motion spec, Y up, metres
        (:func:`~morphplayer.io.load.load_placed`); ``mesh``: the glTF's
        skinned mesh in the same frame, or None.  Cached by file identity
        (path, size, mtime) and options; an InputError is not cached."""
        from ..core.units import transform_mesh
        from ..io.load import load_placed, split_spec
        path = split_spec(spec)[0]
        try:
            st = path.stat()
            ident = (st.st_size, st.st_mtime_ns)
        except OSError:
            ident = None
        key = (str(spec), units, up, ident)
        hit = self._loaded.get(key)
        if hit is not None:
            self._loaded.move_to_end(key)
            self.stats["hits"] += 1
            return hit
        motion, asset, place = load_placed(spec, units, up)
        mesh = None if asset is None or asset.mesh is None else transform_mesh(asset.mesh, place)
        hit = (motion, asset, place, mesh)
        self.stats["loads"] += 1
        self._loaded[key] = hit
        while len(self._loaded) > self.max_loaded:
            self._loaded.popitem(last=False)
        return hit

    def close(self) -> None:
        self._loaded.clear()
        if self._ctx is not None:
            self._ctx.release()
            self._ctx = None


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _Base
except ImportError:    # the batch extra is not installed: run_task still works in-process
    _Base = object


class BatchPlugin(_Base):
    """Gives each Dask worker a :class:`WorkerState` for its life."""
    name = PLUGIN_NAME

    def setup(self, worker):
        self.state = WorkerState()
        # Import the task's code now, while the cluster starts, rather than
        # on each worker's first task (seconds on a cold disk).
        from . import sheet, work  # noqa: F401
        from ..commands import retarget, transition  # noqa: F401
        from ..core import suggest  # noqa: F401
        from ..io import bvh, gltf_append  # noqa: F401
        # the contacts' compiled chain kernels: loaded (or compiled) once per
        # worker, in the background; tasks take the numpy path until ready
        from ..core import plant_kernels
        plant_kernels.warm_up()

    def teardown(self, worker):
        self.state.close()


def _state() -> WorkerState:
    """The current Dask worker's state (a fresh one outside a worker)."""
    try:
        from distributed import get_worker
        plugin = get_worker().plugins.get(PLUGIN_NAME)
        if plugin is not None:
            return plugin.state
    except (ImportError, ValueError):
        pass
    return WorkerState()


def one_line(e: BaseException) -> str:
    """The error as the command line would print it: ``FILE:LINE: what``
    for bad input, ``Type: message`` (first line) for anything else."""
    if isinstance(e, InputError):
        return str(e)
    msg = " ".join(str(e).split()) or "(no message)"
    return f"{type(e).__name__}: {msg}"


def run_task(task, state: WorkerState | None = None) -> dict:
    """Run one :class:`~.tasks.Task`; returns ``{"id", "key", "status": "ok" |
    "failed", "outputs": [{"path" (relative to the task folder), "bytes",
    "sha256"}], "error", "golden", "seconds", "worker"}``.  A failed task
    leaves no output of its own behind (each is written atomically, and
    those of a task that fails half way are removed)."""
    from .tasks import file_hash
    from .work import run_retarget, run_transition
    state = state or _state()
    t0 = time.perf_counter()
    folder = Path(task.folder)
    res = {"id": task.id, "key": task.key, "kind": task.kind, "status": "ok", "outputs": [], "error": None,
           "golden": None, "notes": [], "worker": f"{socket.gethostname()}:{os.getpid()}"}
    written = []
    try:
        fn = run_retarget if task.kind == "retarget" else run_transition
        res["golden"], res["notes"] = fn(state, task, written)   # appends each file it writes
        res["outputs"] = [{"path": p.relative_to(folder).as_posix(), "bytes": p.stat().st_size,
                           "sha256": file_hash(p)} for p in written]
    except Exception as e:  # noqa: BLE001 -- one task's failure, reported, never fatal to the batch
        res.update(status="failed", error=one_line(e), outputs=[])
        for p in written:
            Path(p).unlink(missing_ok=True)
    res["seconds"] = round(time.perf_counter() - t0, 4)
    return res


def run_tasks(tasks, state: WorkerState | None = None) -> list:
    """:func:`run_task` on each of ``tasks`` in turn (a group: one Dask task)."""
    state = state or _state()
    return [run_task(t, state) for t in tasks]
