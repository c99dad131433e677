"""A job's units of work: one :class:`Task` per (clip, target) pair and per
transition pair, each with a *key*: the SHA-256 of its inputs' contents
(clip, target, map file) and of every option that changes its outputs.

The key, not the paths or dates, decides whether a task is done
(:mod:`.manifest`): a clip edited in place reruns, a library moved to another
disk does not.  Hashing reads each input file once per run (SHA-256 runs at
about 1 GB/s: a 2,500-clip CMU library hashes in a few seconds).
"""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path

from ..io.load import is_gltf
from .jobfile import Job

__all__ = ["Task", "expand", "file_hash", "FileHashes", "FORMAT"]

#: Bump when what a task writes changes for the same inputs and options, so
#: that every recorded task reruns.
FORMAT = 1


@dataclass(frozen=True)
class Task:
    """One unit.  ``kind``: ``"retarget"`` (``a`` onto ``b``) or
    ``"transition"`` (``a`` morphing into ``b``); ``a``/``b``: motion specs;
    ``map``: a map path or ``"suggest"``; ``folder``: where its outputs go
    (``OUT/<id>/``); ``options``: a JSON-able dict of what shapes the
    outputs; ``key``: the hash of inputs and options (hex)."""
    id: str
    kind: str
    a: str
    b: str
    map: str
    outputs: tuple
    folder: str
    options: dict
    key: str
    golden: str | None = None


def _slug(spec: str) -> str:
    path, _, anim = spec.partition("#")
    s = Path(path).stem + (f"-{anim}" if anim else "")
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s).strip("._") or "clip"


class FileHashes:
    """SHA-256 of files by (path, size, mtime), each file read once per run."""

    def __init__(self):
        self._seen: dict = {}

    def __call__(self, path) -> str:
        p = Path(path)
        try:
            st = p.stat()
        except OSError:
            return "missing"   # the task fails on it, with the loader's own message
        k = (str(p), st.st_size, st.st_mtime_ns)
        if k not in self._seen:
            self._seen[k] = file_hash(p)
        return self._seen[k]


def file_hash(path, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            b = f.read(chunk)
            if not b:
                break
            h.update(b)
    return h.hexdigest()


def _inputs_hash(hashes: FileHashes, *specs) -> list:
    """``[[spec's #Anim or "", sha256], ...]``: contents, not paths.  A
    ``.gltf`` with external buffers: the buffers count as its content too."""
    out = []
    for s in specs:
        if s is None or s == "suggest":
            out.append(s)
            continue
        path, _, anim = str(s).partition("#")
        entry = [anim, hashes(path)]
        if path.lower().endswith(".gltf"):
            entry += [hashes(p) for p in sorted(Path(path).parent.glob("*.bin"))]
        out.append(entry)
    return out


def _options(job: Job, kind: str) -> dict:
    opts = {"units": job.units, "up": job.up, "align_pose": job.align_pose, "format": FORMAT}
    if "sheet" in job.outputs or "mp4" in job.outputs or kind == "transition":
        opts.update(size=list(job.size), sheet_frames=job.sheet_frames, mp4_fps=job.mp4_fps)
    return opts


def expand(job: Job, hashes: FileHashes | None = None) -> list:
    """Every task of ``job``, in a stable order: sources x targets, then the
    transitions.  ``glb`` is asked of glTF targets only.  Ids are
    ``<source>__<target>`` (file stems, ``-Anim`` for a named glTF clip;
    ``__morph`` after a transition's); a clash gets a numbered suffix."""
    hashes = hashes or FileHashes()
    pairs = [("retarget", s, t, job.map_for(s, t)) for s in job.sources for t in job.targets]
    pairs += [("transition", a, b, m if m is not None else job.map_for(a, b))
              for a, b, m in ((a, b, m if not isinstance(m, dict) else m.get(b, "suggest"))
                              for a, b, m in job.transitions)]
    tasks, used = [], set()
    for kind, a, b, m in pairs:
        base = f"{_slug(a)}__{_slug(b)}" + ("__morph" if kind == "transition" else "")
        tid, n = base, 1
        while tid in used:
            n += 1
            tid = f"{base}_{n}"
        used.add(tid)
        if kind == "retarget":
            # OUT.glb is the target's glTF plus the clip: only a glTF target has one.
            outputs = tuple(o for o in job.outputs if o != "glb" or is_gltf(b.split("#", 1)[0]))
        else:
            outputs = ("bvh",) + (("sheet",) if "sheet" in job.outputs else ())
        options = _options(job, kind)
        golden = None if job.golden is None else job.golden / tid
        # The golden files count as inputs: a new golden reruns the comparison.
        gold = None if golden is None else [[p.name, hashes(p)] for p in sorted(golden.glob("*")) if p.is_file()]
        doc = {"kind": kind, "inputs": _inputs_hash(hashes, a, b, m), "outputs": list(outputs),
               "options": options, "golden": gold}
        key = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
        golden = None if golden is None else str(golden)
        tasks.append(Task(tid, kind, a, b, m, outputs, str(job.out / tid), options, key, golden))
    return tasks
