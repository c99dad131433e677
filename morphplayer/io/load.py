"""One entry point for "a motion argument" / "a skeleton argument" (DESIGN.md).

A spec is a ``.bvh`` file, or a ``.glb``/``.gltf`` file with an optional
``#AnimationName`` (``Fox.glb#Walk``).  Without a name a glTF gives its first
animation, or its bind pose as a one-frame clip when it has none.
"""
from __future__ import annotations

from pathlib import Path

from ..core.motion import Motion, MotionError, rest_motion
from ..core.skeleton import SkeletonError
from ..errors import InputError

MOTION_SUFFIXES = (".bvh", ".glb", ".gltf")


def split_spec(spec) -> tuple[Path, str | None]:
    """``"Fox.glb#Walk"`` -> ``(Path("Fox.glb"), "Walk")``."""
    s = str(spec)
    if "#" in s and Path(s.split("#", 1)[0]).suffix.lower() in (".glb", ".gltf"):
        p, a = s.split("#", 1)
        return Path(p), a
    return Path(s), None


def load_motion(spec, fps: float | None = None) -> Motion:
    """Load the motion a spec names (see module docstring).

    Every failure is an :class:`InputError` naming the file: data that parses
    but is no valid skeleton or motion (NaN, a broken hierarchy) too, so
    callers need no wrapper of their own."""
    path, _ = split_spec(spec)
    try:
        return _load_motion(spec, fps)
    except (MotionError, SkeletonError) as e:
        raise InputError(path, str(e)) from None


def _load_motion(spec, fps):
    path, anim = split_spec(spec)
    suffix = path.suffix.lower()
    if not path.exists():
        raise InputError(path, "no such file")
    if suffix == ".bvh":
        if anim is not None:
            raise InputError(path, f"BVH files hold one motion; '#{anim}' does not apply")
        from .bvh import read_bvh
        m = read_bvh(path)
        return m.resampled(fps) if fps else m
    if suffix in (".glb", ".gltf"):
        from .gltf import read_gltf
        asset = read_gltf(path, fps=fps or 30.0)
        if anim is None:
            if asset.animations:
                return next(iter(asset.animations.values()))
            return rest_motion(asset.skeleton, 1, fps or 30.0)
        if anim not in asset.animations:
            names = ", ".join(repr(a) for a in asset.animations) or "none"
            raise InputError(path, f"no animation named {anim!r} (animations: {names})")
        return asset.animations[anim]
    raise InputError(path, f"unknown file type {suffix or '(none)'}; expected .bvh, .glb or .gltf")
