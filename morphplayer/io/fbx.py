"""FBX through Blender (``bpy``): read by converting once to GLB, cached on
disk; written from our GLB (:func:`write_fbx`, :func:`fbx_bytes`).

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
bpy``, put first on the child's path), else the README's folder for it,
:func:`default_bpy_dir` (``~/.cache/morphplayer/bpy``), when it holds
``bpy``, else this interpreter when it imports ``bpy`` itself.  Without any, reading or writing an FBX is one line
saying how to get it (:func:`check_blender`, which commands call before
computing anything).

Writing: ``retarget``/``transition -o OUT.fbx`` build the GLB they would
write and Blender's glTF importer and FBX exporter turn it into FBX, every
clip a take (``Object|Clip``: reading strips the object names Blender's
importer and exporter put before a take's name, so it reads back as
``Clip``), every frame keyed.  Blender 5.0's FBX importer fails on files
holding a light (a removed Cycles property): the script below works around it.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

from ..errors import InputError

__all__ = ["FBX_SUFFIXES", "blender", "check_blender", "default_bpy_dir", "fbx_to_glb", "gltf_to_fbx", "fbx_bytes", "write_fbx",
           "cache_dir"]

FBX_SUFFIXES = (".fbx",)
CONVERTER = "fbx->glb v3"          # part of the cache key: change it to redo conversions
TIMEOUT_S = 600
_HOW = ("{what} FBX needs Blender as a Python module (Python 3.11): pip install --target "
        "~/.cache/morphplayer/bpy bpy (found there by itself), or another folder with "
        "MORPHPLAYER_BPY_PATH=DIR, or a python that imports bpy as MORPHPLAYER_BPY_PYTHON")

# Run inside Blender: argv[-5:] = mode, source, destination, fps (0: keep),
# take ("": every clip a take of its own, else the scene as one take so named).
_SCRIPT = r"""
import sys, bpy
mode, src, dst, fps, take = sys.argv[-5:]
bpy.ops.wm.read_factory_settings(use_empty=True)
# Blender 5.0's FBX importer sets a Cycles light property that no longer
# exists (lamp.cycles.cast_shadow) and fails on any FBX holding a light (most
# DCC exports, assimp's test models): lights are not read here, so a plain
# point light stands in for one that fails.
try:
    import io_scene_fbx.import_fbx as imp
    _light = imp.blen_read_light
except (ImportError, AttributeError):   # another Blender: its importer as it is
    imp = None
if imp is not None:
    def _read_light(tmpl, obj, settings):
        try:
            return _light(tmpl, obj, settings)
        except AttributeError:
            return bpy.data.lights.new(name=imp.elem_name_ensure_class(obj, b"NodeAttribute"), type="POINT")
    imp.blen_read_light = _read_light
if mode == "fbx2glb":
    bpy.ops.import_scene.fbx(filepath=src)
    # The importer names a take's action "Object|Take" (and Blender's own FBX
    # export names its takes "Object|Action"): give the clips their take's
    # name ("mixamo.com", "Walk"), the armatures' first, keeping any name
    # that would collide.
    obs = sorted(bpy.data.objects, key=lambda o: (o.type != "ARMATURE", -len(o.name)))
    def take(name):
        for o in obs:
            if name.startswith(o.name + "|") and len(name) > len(o.name) + 1:
                return take(name[len(o.name) + 1:])
        return name
    def owner(a):
        return next((o for o in obs if a.name.startswith(o.name + "|")), None)
    acts = sorted(bpy.data.actions, key=lambda a: (getattr(owner(a), "type", "") != "ARMATURE", a.name))
    for a in acts:
        t = take(a.name)
        if t != a.name and t not in bpy.data.actions:
            a.name = t
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_animations=True, export_skins=True,
                              export_yup=True, export_apply=False,
                              export_anim_slide_to_zero=True)   # FBX clips often start at frame 1
else:
    sc = bpy.context.scene
    if float(fps) > 0:
        # The clip's own rate, set before the import: the glTF importer puts
        # key t at frame t * fps, so every key lands on a whole frame and the
        # FBX bake (one key a frame) samples exactly the clip's frames.
        sc.render.fps, sc.render.fps_base = max(1, round(float(fps))), 1.0
    bpy.ops.import_scene.gltf(filepath=src)
    f, r = float(fps), sc.render.fps
    if f > 0 and f != r and abs(f - r) <= 1e-3 * f:
        # A rate a hair off a whole one (CMU's 0.0083333 s frames: 120.0048
        # fps): key k onto frame k, so the FBX holds the clip's own frames at
        # the whole rate (0.004% faster) instead of re-sampling them between
        # keys, an offset that grows along the clip.  (Setting fps_base does
        # not help: Blender's glTF importer and exporter multiply by it.)
        def fcurves(act):
            for layer in getattr(act, "layers", ()):
                for strip in layer.strips:
                    for bag in strip.channelbags:
                        yield from bag.fcurves
        for act in bpy.data.actions:
            for fc in fcurves(act):
                for kp in fc.keyframe_points:
                    kp.co.x *= f / r
                    kp.handle_left.x *= f / r
                    kp.handle_right.x *= f / r
    # The importer's bone display shapes (an Icosphere per armature, kept out
    # of its own exports) are no part of the file: the FBX exporter would
    # write them as meshes.
    hidden = bpy.data.collections.get("glTF_not_exported")
    for o in list(hidden.objects) if hidden else []:
        bpy.data.objects.remove(o)
    # Bake the clips' own frame range (the scene's default starts at frame 1,
    # the imported keys at frame 0 or wherever the clip starts).
    acts = list(bpy.data.actions)
    if acts:
        sc.frame_start = int(round(min(a.frame_range[0] for a in acts)))
        sc.frame_end = int(round(max(a.frame_range[1] for a in acts)))
    for a in acts:
        # Whole-frame ranges: a last key at float32 time 343/120 sits at frame
        # 342.9986, and a bake up to that would drop the clip's last frame.
        lo, hi = a.frame_range
        a.use_frame_range = True
        a.frame_start, a.frame_end = round(lo), max(round(hi), round(lo) + 1)
    # Every clip a take of its own (not again as an NLA strip), or the whole
    # scene as one take (several rigs moving together: the transition's),
    # every frame keyed (no curve simplification: the file plays the frames
    # it was given).
    if take:
        sc.name = take
    bpy.ops.export_scene.fbx(filepath=dst, add_leaf_bones=False, bake_anim=True, bake_anim_use_all_actions=not take,
                             bake_anim_use_nla_strips=False, bake_anim_simplify_factor=0.0,
                             bake_anim_force_startend_keying=True, path_mode="COPY", embed_textures=True)
"""


def cache_dir() -> Path:
    """The folder holding converted FBX files (:func:`~morphplayer.resources.user_cache_dir`)."""
    from ..resources import user_cache_dir
    return user_cache_dir("fbx")


def default_bpy_dir() -> Path:
    """Where the README installs ``bpy`` (``pip install --target`` this folder):
    found without any variable set."""
    from ..resources import user_cache_dir
    return user_cache_dir("bpy")


def blender():
    """``(python executable, environment)`` that runs ``bpy``, or None."""
    exe = os.environ.get("MORPHPLAYER_BPY_PYTHON")
    if exe:
        return exe, dict(os.environ)
    extra = os.environ.get("MORPHPLAYER_BPY_PATH")
    if not extra and (default_bpy_dir() / "bpy").is_dir():
        extra = str(default_bpy_dir())
    if extra:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([extra] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        return sys.executable, env
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable, dict(os.environ)
    return None


def check_blender(where, what: str = "writing") -> None:
    """Raise the one-line :class:`InputError` (naming ``where``) that says how
    to get Blender when none is reachable; commands call it before computing,
    so a run that cannot write its FBX stops at once and writes nothing."""
    if blender() is None:
        raise InputError(where, _HOW.format(what=what))


def _run(mode: str, src: Path, dst: Path, where, fps: float = 0.0, take: str = "") -> None:
    check_blender(where, "reading" if mode == "fbx2glb" else "writing")
    exe, env = blender()
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp{dst.suffix}")
    try:
        r = subprocess.run([exe, "-c", _SCRIPT, mode, str(src), str(tmp), repr(float(fps)), take],
                           env=env,
                           capture_output=True, text=True, timeout=TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        tmp.unlink(missing_ok=True)
        raise InputError(where, f"Blender's conversion took more than {TIMEOUT_S} s") from None
    except OSError as e:
        raise InputError(where, f"cannot run Blender's Python ({exe}): {e.strerror or e}") from None
    if r.returncode != 0 or not tmp.exists() or tmp.stat().st_size == 0:
        tmp.unlink(missing_ok=True)
        lines = [s for s in (r.stderr or r.stdout or "").strip().splitlines() if s.strip()]
        # Blender's last line is often only "Location: .../ops.py:109": say the error.
        errs = [s for s in lines if "Error" in s and not s.startswith("Location:")]
        last = errs[-1] if errs else (lines[-1] if lines else "no output")
        raise InputError(where, f"Blender could not convert the file: {last.strip()}")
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


def gltf_to_fbx(src, dst, fps: float = 0.0) -> Path:
    """Write ``dst`` (.fbx) from a glTF file by Blender (tests make their FBX so).

    ``fps`` (0: Blender's 24): the rate the clips are baked at, one key a
    frame, rounded to a whole number (Blender's glTF importer and exporter
    mishandle fractional rates): a rate within 0.1% of a whole one (CMU's
    120.0048) keeps the clip's frames as they are, one a frame at the whole
    rate; any other is sampled at the whole rate, between its frames."""
    src, dst = Path(src), Path(dst)
    _run("glb2fbx", src, dst, src, fps)
    return dst


def fbx_bytes(glb, where, fps: float = 0.0, take: str = "") -> bytes:
    """The FBX Blender writes from ``glb`` (GLB bytes, or a GLB file).

    Blender works in a private temporary folder.  ``fps``: as in
    :func:`gltf_to_fbx`.  ``take`` (""): every glTF animation becomes a take
    of its own (``Object|Clip``, read back as ``Clip``); a name: the scene
    is one take of that name, every rig playing its first clip (the
    transition's meta-skeleton and both meshes' skins, which play together).
    Blender's FBX is in its own convention: Y up (``axis_up='Y'``, forward
    ``-Z``), lengths in centimetres (100 x our metres, ``UnitScaleFactor``
    1), which FBX readers (Blender, Unity, Unreal, assimp) take as such.
    No Blender, or a conversion that fails: :class:`InputError` naming
    ``where``.
    """
    import tempfile
    with tempfile.TemporaryDirectory(prefix="morphplayer-fbx-") as d:
        src = Path(d) / "in.glb"
        if isinstance(glb, (bytes, bytearray, memoryview)):
            src.write_bytes(glb)
        else:
            src = Path(glb)
        res = Path(d) / "out.fbx"
        _run("glb2fbx", src, res, where, fps, take)
        return res.read_bytes()


def write_fbx(out, glb, fps: float = 0.0, take: str = "") -> Path:
    """Write ``out`` (.fbx) from ``glb`` (:func:`fbx_bytes`) through
    :func:`~morphplayer.errors.atomic_write` (a temporary file beside it,
    then a rename): a failed or killed run leaves nothing under ``out``,
    and every output error is one line naming it."""
    from ..errors import atomic_write, check_output_path
    out = check_output_path(out)
    check_blender(out)
    data = fbx_bytes(glb, out, fps, take)
    with atomic_write(out, "wb") as f:
        f.write(data)
    return out
