"""Where the files that ship beside the code are: ``shaders/`` and ``assets/``.

In a source checkout (and an editable install) they are the top-level folders
of the repository, beside ``morphplayer/``.  A wheel carries them inside the
package, as ``morphplayer/shaders/`` and ``morphplayer/assets/`` (the
``package-dir`` mapping in pyproject.toml), so a non-editable install finds
them without the checkout.  This module is the one place that knows both
layouts; everything else asks it.
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The folder ``name`` ("shaders" or "assets"): inside the installed
    package (a wheel) or at the top of the checkout (source / editable).
    Where neither exists, the checkout's path, so an error names where the
    folder was expected."""
    installed = PACKAGE_DIR / name
    checkout = PACKAGE_DIR.parent / name
    # A wheel install wins: its parent is site-packages, whose ``assets/`` (if
    # some other distribution made one) is not ours.  It counts only when it
    # holds files: a checkout from before the move may keep an untracked
    # morphplayer/assets/__pycache__/ of the old generator package.
    if installed.is_dir() and any(p.is_file() for p in installed.iterdir()):
        return installed
    return checkout


def shader_dir() -> Path:
    """The folder of the ``.glsl`` sources."""
    return data_dir("shaders")


def assets_dir() -> Path:
    """The folder of the built-in assets (demo scene, human/dog/shark GLB and
    BVH, maps; the built-in scenes in its ``scenes/``)."""
    return data_dir("assets")


def asset_path(name: str) -> Path:
    """Path of a built-in asset, e.g. ``asset_path("dog.glb")``."""
    return assets_dir() / name


SCENE_SUFFIX = ".scene.json"


def builtin_scenes() -> dict:
    """The built-in scenes, ``assets/scenes/NAME.scene.json``: ``{NAME: Path}``
    sorted by name (empty where the folder is missing)."""
    folder = assets_dir() / "scenes"
    if not folder.is_dir():
        return {}
    found = (p for p in folder.iterdir() if p.is_file() and p.name.endswith(SCENE_SUFFIX))
    return {p.name[:-len(SCENE_SUFFIX)]: p for p in sorted(found)}


def user_cache_dir(kind: str) -> Path:
    """The folder for cached ``kind`` files (``"surface"`` correspondences,
    ``"fbx"`` conversions): ``$MORPHPLAYER_CACHE_DIR/KIND``, else
    ``$XDG_CACHE_HOME/morphplayer/KIND``, else ``~/.cache/morphplayer/KIND``."""
    env = os.environ.get("MORPHPLAYER_CACHE_DIR")
    if env:
        return Path(env) / kind
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "morphplayer" / kind
