"""``morphplayer demo``: the built-in dog -> human morph.

With a display, the player window opens on the built-in ``demo.scene.json``
(:func:`morphplayer.resources.asset_path`).
Without one (no ``DISPLAY``, a CI machine), it says so and captures the demo
headless instead, exactly as ``morphplayer render`` would: an MP4 and a
contact sheet in ``./morphplayer-demo/``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ..resources import asset_path

OUT_DIR = Path("morphplayer-demo")


def demo_scene() -> Path:
    """The built-in scene, ``demo.scene.json`` of the built-in assets (the
    checkout's ``assets/``, or the copy a wheel ships inside the package)."""
    scene = asset_path("demo.scene.json")
    if not scene.is_file():
        raise InputError(scene, "the built-in demo scene is missing from this installation")
    return scene


def register(sub):
    p = sub.add_parser("demo", help="play the built-in dog -> human morph (a window, or a headless capture)",
                       description="Open the player on the built-in scene (a walking dog morphing into a "
                                   "walking man).  Without a display, render it headless to "
                                   f"{OUT_DIR}/demo.mp4 and a contact sheet instead.")
    p.add_argument("--headless", action="store_true", help="capture headless even where a display exists")
    p.add_argument("-o", "--output", default=str(OUT_DIR), metavar="DIR",
                   help=f"folder for the headless capture (default ./{OUT_DIR})")
    p.add_argument("--size", default="1280x720", metavar="WxH",
                   help="window / capture size (default 1280x720)")
    p.set_defaults(func=run)


def run(args) -> int:
    from .render import parse_size
    scene = demo_scene()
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
    return capture_headless(scene, Path(args.output), size)


def capture_headless(scene: Path, out_dir: Path, size) -> int:
    """What ``morphplayer render SCENE -o DIR/demo.mp4`` does, with its progress bar."""
    from . import render
    from ..errors import output_folder
    output_folder(out_dir)
    mp4 = out_dir / "demo.mp4"
    # Parse through the render command's own parser, so its defaults (and any
    # option it gains) apply exactly as on its command line.
    parser = argparse.ArgumentParser(prog="morphplayer")
    render.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["render", str(scene), "-o", str(mp4), "--size", f"{size[0]}x{size[1]}"])
    rc = args.func(args)
    if rc == 0:
        print(f"wrote {mp4} and {mp4.with_suffix('.contact.png')}")
    return rc
