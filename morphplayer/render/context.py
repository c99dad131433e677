"""The one place OpenGL contexts are made (DESIGN.md).

Headless work (capture, tests, CI) uses an EGL standalone context: Mesa's
llvmpipe on machines without a GPU, the GPU's driver where there is one.  The
interactive window (glfw, in ``ui/``) wraps its own context with
:func:`wrap_current_context` so the same :class:`~morphplayer.render.Renderer`
draws into either.

A missing EGL is bad *environment* rather than a bug, so it is reported as a
one-line :class:`GLUnavailable` (an ``InputError``: exit status 2) that says
how to get it, never a traceback.
"""
from __future__ import annotations

import os

import moderngl

from ..errors import InputError

GL_VERSION = 330  # OpenGL 3.3 core: everything in shaders/ targets it

#: Debian/Ubuntu package names; named in the error so users know what to install.
EGL_HINT = ("install the EGL runtime (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0; "
            "Fedora: mesa-libEGL) or run on a machine with a GPU driver")


class GLUnavailable(InputError):
    """No usable OpenGL 3.3 context could be created."""

    def __init__(self, message: str):
        super().__init__("EGL", message)


def create_headless_context(require: int = GL_VERSION) -> moderngl.Context:
    """A standalone EGL context, OpenGL ``require`` (3.3 core) or newer.

    ``MORPHPLAYER_LIBEGL`` names the EGL library to load (default: the system's
    ``libEGL.so.1``), for machines with several GL stacks.
    """
    kwargs = {}
    lib = os.environ.get("MORPHPLAYER_LIBEGL")
    if lib:
        kwargs["libegl"] = lib
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=require, **kwargs)
    except Exception as e:  # glcontext raises plain Exceptions with a C-level message
        detail = " ".join(str(e).split()) or type(e).__name__
        raise GLUnavailable(f"cannot create an OpenGL {require // 100}.{require // 10 % 10} "
                            f"context through EGL ({detail}); {EGL_HINT}") from None
    return ctx


def wrap_current_context(require: int = GL_VERSION) -> moderngl.Context:
    """A moderngl context around the window's current context (glfw)."""
    return moderngl.create_context(require=require)


def describe(ctx: moderngl.Context) -> str:
    """One line naming the GL implementation (benchmarks and reports print it)."""
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')} / OpenGL {info.get('GL_VERSION', '?')}"
