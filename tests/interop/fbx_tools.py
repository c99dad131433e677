"""What the FBX tests share: finding Blender, assimp and assimp's test
models, and reading one number out of a binary FBX without either.

Blender (``bpy``) is our FBX reader and writer (morphplayer/io/fbx.py);
assimp (Debian ``assimp-utils``: the ``assimp`` command) is a second,
independent reader: ``assimp export IN.fbx OUT.glb -fglb2`` gives the FBX's
nodes and takes in the file's own units (centimetres for every file here,
whatever its ``UnitScaleFactor``), which our glTF reader then reads.
assimp's test models (Debian ``assimp-testmodels``, BSD-3-Clause, under
``/usr/share/assimp/models``, or ``$MORPHPLAYER_ASSIMP_MODELS``) hold two
FBX files with a skinned mesh, a skeleton and an animation.
"""
from __future__ import annotations

import os
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from morphplayer.io import fbx

needs_blender = pytest.mark.skipif(fbx.blender() is None, reason="Blender's Python module (bpy) is not installed: "
                                   "pip install --target DIR bpy and set MORPHPLAYER_BPY_PATH=DIR")


def assimp_models() -> Path:
    """assimp's FBX test models folder, or skip saying how to get it."""
    d = Path(os.environ.get("MORPHPLAYER_ASSIMP_MODELS", "/usr/share/assimp/models")) / "FBX"
    if not (d / "huesitos.fbx").is_file():
        pytest.skip(f"assimp's test models not found under {d.parent}: apt-get install assimp-testmodels "
                    "(or set MORPHPLAYER_ASSIMP_MODELS)")
    return d


def assimp_glb(src, dst) -> Path:
    """``src`` (.fbx) as read by assimp, written as GLB ``dst``; skips without assimp."""
    exe = shutil.which("assimp")
    if exe is None:
        pytest.skip("assimp is not installed (the second FBX reader): apt-get install assimp-utils")
    r = subprocess.run([exe, "export", str(src), str(dst), "-fglb2"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and Path(dst).is_file(), r.stderr or r.stdout
    return Path(dst)


def fbx_double(data: bytes, name: bytes) -> float:
    """The first ``P: "name", "double", ...`` property of a binary FBX.

    A property record lists its values one after another, each a type code
    and its data: strings ``S`` (uint32 length, bytes) for the name, type,
    label and flags, then the value, ``D`` (float64)."""
    i = data.index(b"S" + struct.pack("<I", len(name)) + name) + 5 + len(name)
    while data[i:i + 1] == b"S":
        (n,) = struct.unpack_from("<I", data, i + 1)
        i += 5 + n
    assert data[i:i + 1] == b"D", f"{name!r} is not a double"
    return struct.unpack_from("<d", data, i + 1)[0]
