"""FBX input through Blender (``bpy``): converted once to GLB, cached on disk.

FBX has no open specification; Blender's importer is the most faithful free
reader of skins and animations (Mixamo, Unity and Unreal exports), and its
glTF exporter writes what :mod:`.gltf` reads.  So an ``.fbx`` is converted
by Blender into a GLB (skins, animations, Y up, metres: Blender applies the
FBX unit scale), and the GLB is read as any other.

Where: ``$MORPHPLAYER_CACHE_DIR/fbx`` if set, else
``$XDG_CACHE_HOME/morphplayer/fbx`` (``~/.cache/morphplayer/fbx``), one file
``<sha256 of the FBX bytes and CONVERTER>.glb``; written under a temporary
name and renamed, so a killed conversion leaves nothing a later run takes
for a result.

Which Blender: ``bpy`` pins its own numpy (1.26 for bpy 5.0 on Python 3.11),
so it usually lives outside the project's environment and runs in a child
process: ``$MORPHPLAYER_BPY_PYTHON`` (an interpreter that imports ``bpy``),
else ``$MORPHPLAYER_BPY_PATH`` (a folder from ``pip install --target DIR
bpy``, put first on the child's path), else this interpreter when it
imports ``bpy`` itself.  Without any, reading an FBX is one line saying how
to get it.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

from ..errors import InputError

__all__ = ["FBX_SUFFIXES", "blender", "fbx_to_glb", "gltf_to_fbx", "cache_dir"]

FBX_SUFFIXES = (".fbx",)
CONVERTER = "fbx->glb v2"          # part of the cache key: change it to redo conversions
TIMEOUT_S = 600
_HOW = ("reading FBX needs Blender as a Python module: pip install bpy (Python 3.11) into an "
        "environment of its own and set MORPHPLAYER_BPY_PYTHON to its python, or "
        "pip install --target DIR bpy and set MORPHPLAYER_BPY_PATH=DIR")

# Run inside Blender: argv[-3:] = mode, source, destination.
_SCRIPT = r"""
import sys, bpy
mode, src, dst = sys.argv[-3:]
bpy.ops.wm.read_factory_settings(use_empty=True)
if mode == "fbx2glb":
    bpy.ops.import_scene.fbx(filepath=src)
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_animations=True, export_skins=True,
                              export_yup=True, export_apply=False,
                              export_anim_slide_to_zero=True)   # FBX clips often start at frame 1
else:
    bpy.ops.import_scene.gltf(filepath=src)
    # Bake the clips' own frame range (the scene's default starts at frame 1,
    # the imported keys at frame 0 or wherever the clip starts).
    acts = list(bpy.data.actions)
    if acts:
        sc = bpy.context.scene
        sc.frame_start = int(round(min(a.frame_range[0] for a in acts)))
        sc.frame_end = int(round(max(a.frame_range[1] for a in acts)))
    bpy.ops.export_scene.fbx(filepath=dst, add_leaf_bones=False, bake_anim=True, path_mode="COPY",
                             embed_textures=True)
"""


def cache_dir() -> Path:
    """The folder holding converted FBX files (:func:`~morphplayer.resources.user_cache_dir`)."""
    from ..resources import user_cache_dir
    return user_cache_dir("fbx")


def blender():
    """``(python executable, environment)`` that runs ``bpy``, or None."""
    exe = os.environ.get("MORPHPLAYER_BPY_PYTHON")
    if exe:
        return exe, dict(os.environ)
    extra = os.environ.get("MORPHPLAYER_BPY_PATH")
    if extra:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([extra] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        return sys.executable, env
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable, dict(os.environ)
    return None


def _run(mode: str, src: Path, dst: Path, where) -> None:
    bl = blender()
    if bl is None:
        raise InputError(where, _HOW)
    exe, env = bl
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp{dst.suffix}")
    try:
        r = subprocess.run([exe, "-c", _SCRIPT, mode, str(src), str(tmp)], env=env, capture_output=True,
                           text=True, timeout=TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        tmp.unlink(missing_ok=True)
        raise InputError(where, f"Blender's conversion took more than {TIMEOUT_S} s") from None
    except OSError as e:
        raise InputError(where, f"cannot run Blender's Python ({exe}): {e.strerror or e}") from None
    if r.returncode != 0 or not tmp.exists() or tmp.stat().st_size == 0:
        tmp.unlink(missing_ok=True)
        lines = [s for s in (r.stderr or r.stdout or "").strip().splitlines() if s.strip()]
        raise InputError(where, f"Blender could not convert the file: {lines[-1] if lines else 'no output'}")
    os.replace(tmp, dst)


def fbx_to_glb(path) -> Path:
    """The cached GLB of FBX file ``path`` (converted by Blender on first use)."""
    path = Path(path)
    from .readfile import MAX_ASSET_BYTES, read_input
    data = read_input(path, MAX_ASSET_BYTES, "FBX file")   # regular files only, capped before reading
    key = hashlib.sha256(CONVERTER.encode() + b"\0" + data).hexdigest()
    d = cache_dir()
    out = d / f"{key}.glb"
    if out.exists():
        return out
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(d, f"cannot create the FBX cache folder: {e.strerror or e}") from None
    _run("fbx2glb", path, out, path)
    return out


def gltf_to_fbx(src, dst) -> Path:
    """Write ``dst`` (.fbx) from a glTF file by Blender (tests make their FBX so)."""
    src, dst = Path(src), Path(dst)
    _run("glb2fbx", src, dst, src)
    return dst

