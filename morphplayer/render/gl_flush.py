"""``glFlush`` for the current context (moderngl has no binding for it).

Why it matters (issue 16): llvmpipe bins draws on the calling thread and
rasterises a "scene" on its own worker threads only once it is flushed
(``glFlush``, a framebuffer change, or a call that must wait for pixels: a
blit, a read, a write to a texture or buffer queued draws use).  The player
issues the 3D view first and builds the UI in Python after it; a flush
between the two lets llvmpipe's threads rasterise the view while Python
runs, instead of leaving the binned view waiting for the first blit.

On a GPU driver ``glFlush`` is cheap and harmless.  It is a GL 1.0 entry
point, exported by every GL library; it is looked up once.  Where no GL
library can be found (an unusual setup), :func:`flush` does nothing: it is a
performance hint, never needed for correct pixels.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys

_FLUSH = None
_LOOKED_UP = False

# glvnd's dispatch library first (it forwards to whichever context is current,
# EGL or GLX), then the classic libGL; macOS and Windows name theirs differently.
_LIBS = {"darwin": ("/System/Library/Frameworks/OpenGL.framework/OpenGL",),
         "win32": ("opengl32",)}.get(sys.platform, ("libOpenGL.so.0", "libGL.so.1", "libGL.so"))


def _lookup():
    for name in _LIBS:
        try:
            lib = ctypes.WinDLL(name) if sys.platform == "win32" else ctypes.CDLL(name)  # type: ignore[attr-defined]
        except OSError:
            continue
        f = getattr(lib, "glFlush", None)
        if f is not None:
            f.restype, f.argtypes = None, []
            return f
    return None


def flush() -> bool:
    """``glFlush()`` on the calling thread's current GL context; whether a
    ``glFlush`` was found (False: nothing was done)."""
    global _FLUSH, _LOOKED_UP
    if not _LOOKED_UP:
        _FLUSH, _LOOKED_UP = _lookup(), True
    if _FLUSH is None:
        return False
    _FLUSH()
    return True
