"""``morphplayer demo [NAME]``: the built-in scenes, the paper's results.

``NAME`` is one of the built-in scenes (``assets/scenes/NAME.scene.json``,
:func:`morphplayer.resources.builtin_scenes`): ``dog-to-man`` (the default:
the walking dog morphing into the walking man), ``dog-on-man``,
``shark-on-man``, ...; ``--list`` prints each with its one-line description.
An unknown name is one line listing the known ones, exit 2.

With a display, the player window opens on the scene.  Without one (no
``DISPLAY``, a CI machine), it says so and captures the scene headless
instead, exactly as ``morphplayer render`` would: an MP4 and a contact sheet
in ``./morphplayer-demo/`` (``demo.mp4`` for the default, ``NAME.mp4`` for a
named scene).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import InputError
from ..resources import asset_path, builtin_scenes

OUT_DIR = Path("morphplayer-demo")
DEFAULT = "dog-to-man"


def demo_scene(name: str | None = None) -> Path:
    """The built-in scene ``name`` (default :data:`DEFAULT`) in the built-in
    assets (the checkout's ``assets/scenes/``, or the copy a wheel ships inside
    the package); InputError naming the known scenes for an unknown one."""
    scenes = builtin_scenes()
    if name is None and DEFAULT not in scenes:       # an older assets folder: the one demo scene
        name, scenes = DEFAULT, {DEFAULT: asset_path("demo.scene.json")}
    name = DEFAULT if name is None else name
    if name not in scenes:
        known = ", ".join(scenes) or "none installed"
        raise InputError("demo", f"no built-in scene {name!r} (known: {known}; morphplayer demo --list)")
    scene = scenes[name]
    if not scene.is_file():
        raise InputError(scene, "the built-in demo scene is missing from this installation")
    return scene


def describe(path: Path) -> str:
    """A scene file's one-line ``description`` ("" when it has none)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, ValueError) as e:
        raise InputError(path, f"cannot read the built-in scene ({e})") from None
    return " ".join(str(doc.get("description", "")).split()) if isinstance(doc, dict) else ""


def list_scenes(out=None) -> int:
    """Print ``NAME  description`` for each built-in scene, the default marked."""
    out = sys.stdout if out is None else out
    scenes = builtin_scenes()
    width = max((len(n) for n in scenes), default=0)
    for name, path in scenes.items():
        mark = " (default)" if name == DEFAULT else ""
        print(f"{name:<{width}}  {describe(path)}{mark}", file=out)
    return 0


def register(sub):
    p = sub.add_parser("demo", help="play a built-in scene: the dog -> man morph by default (a window, or a "
                                    "headless capture)",
                       description="Open the player on a built-in scene: NAME from --list, by default "
                                   f"{DEFAULT} (a walking dog morphing into a walking man).  Without a display, "
                                   f"render it headless to {OUT_DIR}/demo.mp4 (NAME.mp4 for a named scene) and "
                                   "a contact sheet instead.")
    p.add_argument("name", nargs="?", metavar="NAME", help=f"built-in scene (default {DEFAULT}; see --list)")
    p.add_argument("--list", action="store_true", help="list the built-in scenes with a line about each")
    p.add_argument("--headless", action="store_true", help="capture headless even where a display exists")
    p.add_argument("-o", "--output", default=str(OUT_DIR), metavar="DIR",
                   help=f"folder for the headless capture (default ./{OUT_DIR})")
    p.add_argument("--size", default="1280x720", metavar="WxH",
                   help="window / capture size (default 1280x720)")
    p.set_defaults(func=run)


def run(args) -> int:
    from .render import parse_size
    if args.list:
        return list_scenes()
    scene = demo_scene(args.name)
    size = parse_size(args.size)
    if not args.headless:
        from ..ui.window import NoDisplay, init_glfw
        import glfw
        why = init_glfw()
        if why is None:
            glfw.terminate()
            from ..ui.window import run_window
            try:
                run_window(scene, size=size, autosave=None, play=True)
                return 0
            except NoDisplay as e:
                why = e.message
        print(f"morphplayer: no display ({why}); capturing the demo headless instead", file=sys.stderr)
    return capture_headless(scene, Path(args.output), size, "demo" if args.name is None else args.name)


def capture_headless(scene: Path, out_dir: Path, size, stem: str = "demo") -> int:
    """What ``morphplayer render SCENE -o DIR/STEM.mp4`` does, with its progress bar."""
    from . import render
    from ..errors import output_folder
    output_folder(out_dir)
    mp4 = out_dir / f"{stem}.mp4"
    # Parse through the render command's own parser, so its defaults (and any
    # option it gains) apply exactly as on its command line.
    parser = argparse.ArgumentParser(prog="morphplayer")
    render.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["render", str(scene), "-o", str(mp4), "--size", f"{size[0]}x{size[1]}"])
    rc = args.func(args)
    if rc == 0:
        print(f"wrote {mp4} and {mp4.with_suffix('.contact.png')}")
    return rc
