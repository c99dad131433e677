"""Shader sources: the top-level ``shaders/*.glsl`` (package data in a wheel).

Files hold no ``#version`` line; :func:`source` prepends ``#version 330 core``
and any ``#define`` lines, so one file serves several variants (linear blend
and dual-quaternion skinning).  A line ``#include "name.glsl"`` (GLSL has no
include) is replaced by that file of the same folder, itself expanded, so a
piece two shaders share (the joint-texture fetch of linear blend skinning,
``skin_lbs.glsl``) is written once; a missing file or an include cycle is a
:class:`ShaderIncludeError` naming the including file and line.  ``#line``
directives keep the compiler's messages on the right file (source string 0:
the named shader, k: its k-th include in order) and line.  (moderngl's own
``ctx.includes`` would resolve ``#include`` too, but without cycles caught,
line directives or the file in its errors; it also matches the text inside
comments, so an expanded source holds none.)  Sources are read when a
Renderer is built, never cached at module level.
"""
from __future__ import annotations

import re

from ..resources import shader_dir

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*(//.*)?$')


class ShaderIncludeError(ValueError):
    """An ``#include`` that names no shader file, or includes itself."""


def load_shader(name: str) -> str:
    """Text of ``shaders/<name>.glsl`` as written (no version line, includes
    not expanded): the one reader of shader files, for a checkout and an
    installed wheel alike."""
    return (shader_dir() / f"{name}.glsl").read_text(encoding="utf-8")


def expand(name: str, folder=None) -> str:
    """Text of ``shaders/<name>.glsl`` (``folder``: another shader folder) with
    every ``#include "file.glsl"`` replaced by that file, recursively, each
    framed by ``#line`` directives."""
    folder = shader_dir() if folder is None else folder
    files: list[str] = []          # source string numbers of the included files, in order

    def one(file: str, chain: tuple) -> list[str]:
        number = files.index(file) if file in files else len(files)
        if file not in files:
            files.append(file)
        out = []
        text = (folder / file).read_text(encoding="utf-8")
        for i, line in enumerate(text.splitlines(), 1):
            m = _INCLUDE.match(line)
            if m is None:
                out.append(line)
                continue
            inc = m.group(1)
            if inc in chain + (file,):
                loop = " -> ".join(chain + (file, inc))
                raise ShaderIncludeError(f"{file}:{i}: #include \"{inc}\" includes itself ({loop})")
            if not (folder / inc).is_file():
                raise ShaderIncludeError(f"{file}:{i}: #include \"{inc}\": no such shader file in {folder}")
            out.append(f"#line 1 {files.index(inc) if inc in files else len(files)}")
            out.extend(one(inc, chain + (file,)))
            out.append(f"#line {i + 1} {number}")
        return out

    return "\n".join(one(f"{name}.glsl", ())) + "\n"


def source(name: str, defines: dict | None = None, version: str = "330 core") -> str:
    """Text of ``shaders/<name>.glsl``, includes expanded, with a version line and ``defines``."""
    text = expand(name)
    head = [f"#version {version}"]
    for k, v in (defines or {}).items():
        head.append(f"#define {k} {v}")
    # "#line 1 0" keeps the compiler's line numbers equal to the file's.
    return "\n".join(head) + "\n#line 1 0\n" + text


def program(ctx, vertex: str, fragment: str | None = None, defines: dict | None = None,
            varyings: tuple = ()):
    """Compile and link a program from named shader files."""
    return ctx.program(vertex_shader=source(vertex, defines),
                       fragment_shader=source(fragment, defines) if fragment else None,
                       varyings=list(varyings))
