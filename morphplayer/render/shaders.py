"""Shader sources: the top-level ``shaders/*.glsl`` (package data in a wheel).

Files hold no ``#version`` line; :func:`source` prepends ``#version 330 core``
and any ``#define`` lines, so one file serves several variants (linear blend
and dual-quaternion skinning).  Sources are read when a Renderer is built,
never cached at module level.
"""
from __future__ import annotations

from ..resources import shader_dir


def load_shader(name: str) -> str:
    """Text of ``shaders/<name>.glsl`` as written (no version line): the one
    reader of shader files, for a checkout and an installed wheel alike."""
    return (shader_dir() / f"{name}.glsl").read_text(encoding="utf-8")


def source(name: str, defines: dict | None = None, version: str = "330 core") -> str:
    """Text of ``shaders/<name>.glsl`` with a version line and ``defines``."""
    text = load_shader(name)
    head = [f"#version {version}"]
    for k, v in (defines or {}).items():
        head.append(f"#define {k} {v}")
    # "#line 1" keeps the compiler's line numbers equal to the file's.
    return "\n".join(head) + "\n#line 1\n" + text


def program(ctx, vertex: str, fragment: str | None = None, defines: dict | None = None,
            varyings: tuple = ()):
    """Compile and link a program from named shader files."""
    return ctx.program(vertex_shader=source(vertex, defines),
                       fragment_shader=source(fragment, defines) if fragment else None,
                       varyings=list(varyings))
