"""One entry point for "a motion argument" / "a skeleton argument" (DESIGN.md).

A spec is a ``.bvh`` file, or a glTF file (``.glb``/``.gltf``, or the GLB
flavours ``.vrm``, a VRM avatar, and ``.vrma``, a VRM Animation) with an
optional ``#AnimationName`` (``Fox.glb#Walk``).  Without a name a glTF gives its first
animation, or its bind pose as a one-frame clip when it has none.
"""
from __future__ import annotations

from pathlib import Path

from ..core.motion import Motion, MotionError, rest_motion
from ..core.skeleton import SkeletonError
from ..errors import InputError

# Every suffix read as glTF: the one list the CLI, scenes and the UI check.
GLTF_SUFFIXES = (".glb", ".gltf", ".vrm", ".vrma")
FBX_SUFFIXES = (".fbx",)     # read through Blender into a cached GLB (io/fbx.py)
MOTION_SUFFIXES = (".bvh",) + GLTF_SUFFIXES + FBX_SUFFIXES


def is_gltf(path) -> bool:
    """Whether ``path`` (a file, not a ``#Anim`` spec) is read as glTF."""
    return Path(path).suffix.lower() in GLTF_SUFFIXES


def split_spec(spec) -> tuple[Path, str | None]:
    """``"Fox.glb#Walk"`` -> ``(Path("Fox.glb"), "Walk")``."""
    s = str(spec)
    if "#" in s and (is_gltf(s.split("#", 1)[0]) or Path(s.split("#", 1)[0]).suffix.lower() in FBX_SUFFIXES):
        p, a = s.split("#", 1)
        return Path(p), a
    return Path(s), None


def load_motion(spec, fps: float | None = None) -> Motion:
    """Load the motion a spec names (see module docstring).

    Every failure is an :class:`InputError` naming the file: data that parses
    but is no valid skeleton or motion (NaN, a broken hierarchy) too, so
    callers need no wrapper of their own."""
    return load_motion_and_asset(spec, fps)[0]


def load_motion_and_asset(spec, fps: float | None = None):
    """``(motion, asset)``: as :func:`load_motion`, plus the glTF asset it came
    from (``None`` for BVH), so a caller that also wants the file's mesh or
    its list of animations does not read the file twice."""
    path, _ = split_spec(spec)
    try:
        return _load_motion(spec, fps)
    except (MotionError, SkeletonError) as e:
        raise InputError(path, str(e)) from None


def unnamed_choice_note(spec, asset) -> str | None:
    """For a glTF spec without ``#Name`` whose file holds several animations:
    a one-line note saying which one plays and how to pick another (a
    retargeted clip is appended after the file's own, so it is never the one
    played by default).  ``None`` when there is nothing to choose."""
    path, anim = split_spec(spec)
    if asset is None or anim is not None or len(asset.animations) < 2:
        return None
    names = list(asset.animations)
    shown = ", ".join(names[:6]) + (", ..." if len(names) > 6 else "")
    return (f"{path.name} has {len(names)} animations ({shown}); playing {names[0]!r}; "
            f"pick another as {path.name}#NAME, e.g. {path.name}#{names[-1]}")


def _load_motion(spec, fps):
    path, anim = split_spec(spec)
    suffix = path.suffix.lower()
    from .readfile import check_path_text
    check_path_text(path)
    if not path.exists() and not path.is_symlink():  # a link loop: the reader says so
        raise InputError(path, "no such file")
    if suffix == ".bvh":
        if anim is not None:
            raise InputError(path, f"BVH files hold one motion; '#{anim}' does not apply")
        from .bvh import read_bvh
        m = read_bvh(path)
        return (m.resampled(fps) if fps else m), None
    if suffix in GLTF_SUFFIXES + FBX_SUFFIXES:
        from .gltf import read_gltf
        if suffix in FBX_SUFFIXES:
            from .fbx import fbx_to_glb
            asset = read_gltf(fbx_to_glb(path), fps=fps or 30.0)
            asset.path = path
        else:
            asset = read_gltf(path, fps=fps or 30.0)
        if anim is None:
            if asset.animations:
                return next(iter(asset.animations.values())), asset
            return rest_motion(asset.skeleton, 1, fps or 30.0), asset
        if anim not in asset.animations:
            names = ", ".join(repr(a) for a in asset.animations) or "none"
            raise InputError(path, f"no animation named {anim!r} (animations: {names})")
        return asset.animations[anim], asset
    raise InputError(path, f"unknown file type {suffix or '(none)'}; expected {', '.join(MOTION_SUFFIXES)}")


def declared_convention(spec) -> tuple:
    """``(units, up)`` the file format declares: glTF says metres and Y up;
    BVH says nothing (``(None, None)``)."""
    path, _ = split_spec(spec)
    return ("m", "Y") if is_gltf(path) or path.suffix.lower() in FBX_SUFFIXES else (None, None)


def load_placed(spec, units="auto", up="auto", fps: float | None = None):
    """``(motion, asset, placement)``: the motion a spec names converted into
    the canonical frame (Y up, metres; :mod:`morphplayer.core.units`), the
    glTF asset it came from (its mesh still in the file's frame: convert it
    with :func:`~morphplayer.core.units.transform_mesh`) and the
    :class:`~morphplayer.core.units.Placement` recording the conversion.
    ``units``/``up``: ``"auto"`` (detected), a unit name or number / ``"Y"``,
    ``"Z"``; a bad value is an :class:`InputError` naming the option."""
    from ..core.units import parse_units, parse_up, resolve, to_canonical
    try:
        parse_units(units)
    except ValueError as e:
        raise InputError("--units", str(e)) from None
    try:
        parse_up(up)
    except ValueError as e:
        raise InputError("--up", str(e)) from None
    motion, asset = load_motion_and_asset(spec, fps)
    du, dup = declared_convention(spec)
    path, _ = split_spec(spec)
    try:
        placement = resolve(motion, units, up, du, dup)
        return to_canonical(motion, placement), asset, placement
    except (MotionError, SkeletonError) as e:
        raise InputError(path, str(e)) from None
