"""Disk cache of surface correspondences (:mod:`.surface_map`), one file per
character pair and map.

Where: ``$MORPHPLAYER_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/morphplayer``,
else ``~/.cache/morphplayer``; files ``surface/<sha256>.npz``.  The key hashes
everything the correspondence is computed from -- both meshes' geometry and
skin, the common pose's skinning matrices and the vertex regions (which carry
the map, the alignment and the meta-skeleton), the poses the partner field
is untangled at, and :data:`VERSION`, so a
changed input or method never reads a stale file.  Writes are atomic (a
crash leaves no partial file); a cache that cannot be written or read is
skipped silently: the map is then computed each time.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..errors import InputError, atomic_write

__all__ = ["cache_dir", "cache_key", "load", "store", "VERSION"]

VERSION = 5  # 2: the untangled meta-mesh positions and normals cached with the map; 3: and its weights;
#             4: the untangling's gradient descent (other partner positions);
#             5: the untangling on the active set (same rounds, partners within 1e-9 of v4's)


def cache_dir() -> Path:
    """The folder holding cached correspondences (see module docstring)."""
    from ..resources import user_cache_dir
    return user_cache_dir("surface")


def cache_key(*arrays) -> str:
    """sha256 hex of :data:`VERSION` and ``arrays`` (dtype, shape and bytes each)."""
    h = hashlib.sha256(f"surface-map v{VERSION}".encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def load(key: str) -> dict | None:
    """The cached arrays for ``key``, or None (missing or unreadable)."""
    p = cache_dir() / f"{key}.npz"
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError):
        return None


def store(key: str, arrays: dict) -> bool:
    """Write ``arrays`` under ``key`` atomically; False where the cache
    folder cannot be written (not an error: the cache is an optimisation)."""
    try:
        with atomic_write(cache_dir() / f"{key}.npz") as f:
            np.savez(f, **arrays)
        return True
    except (InputError, OSError):
        return False
