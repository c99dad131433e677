"""A key for everything that decides the 3D view's image, so that a frame
whose inputs are all unchanged (playback paused, no input) reuses the last
image instead of drawing it again (:meth:`Renderer.draw`, issue 16).

The key is built from plain data only: numpy arrays by dtype, shape and
bytes; numbers, strings, booleans and None by ``repr``; tuples, lists,
dicts and dataclasses element by element; a renderer's character handle
(``handle_type``) by its id.  Anything else gives no key (None), and None never equals a key, so
an input this module does not know about always draws: the cache can only
be skipped, never wrong about a type it cannot read.
"""
from __future__ import annotations

import dataclasses

import numpy as np

_PLAIN = (int, float, bool, str, bytes, type(None), np.generic)


class _NoKey(Exception):
    pass


def _encode(obj, out: list, handle_type=None) -> None:
    if isinstance(obj, np.ndarray):
        out += [b"A", obj.dtype.str.encode(), repr(obj.shape).encode(), np.ascontiguousarray(obj).tobytes()]
    elif isinstance(obj, _PLAIN):
        out += [b"P", type(obj).__name__.encode(), repr(obj).encode()]
    elif isinstance(obj, (tuple, list)):
        out += [b"L", str(len(obj)).encode()]
        for o in obj:
            _encode(o, out, handle_type)
    elif isinstance(obj, dict):
        out += [b"D", str(len(obj)).encode()]
        for k in sorted(obj, key=repr):
            _encode(k, out, handle_type)
            _encode(obj[k], out, handle_type)
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out += [b"C", type(obj).__qualname__.encode()]
        for f in dataclasses.fields(obj):
            _encode(getattr(obj, f.name), out, handle_type)
    elif handle_type is not None and isinstance(obj, handle_type):   # its id names the GPU data
        out += [b"H", str(obj.id).encode()]
    else:
        raise _NoKey(type(obj).__name__)


def frame_key(*parts, handle_type=None) -> bytes | None:
    """Bytes that differ whenever any of ``parts`` differs (by the rules
    above), or None where some part is of a type the key cannot read;
    ``handle_type``: the class whose instances are keyed by their ``id``."""
    out: list = []
    try:
        for p in parts:
            _encode(p, out, handle_type)
    except _NoKey:
        return None
    # Each piece's length first, so no two different inputs join to the same bytes.
    return b"".join(len(b).to_bytes(8, "little") + b for b in out)
