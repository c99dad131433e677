"""``morphplayer view [SCENE]``: the interactive player window.

``--exit-after N --screenshot OUT.png`` runs N frames (the clock stepping
1/60 s per frame, so the result is reproducible) and saves the window: for
tests, docs and CI.  ``--headless`` draws the same UI into an offscreen EGL
framebuffer instead of a window (no display needed).

``--units``/``--up``/``--align-pose`` (:mod:`.character_options`) change the
opened scene's characters as the Characters and Alignment panels would;
unset, the scene file's own settings stand.
"""
from __future__ import annotations

import sys

from ..errors import InputError
from .character_options import add_options, check_align, per_input


def register(sub):
    p = sub.add_parser("view", help="open the player window (on a scene; without one, on the built-in scene)",
                       description="Open the interactive player: load two characters, pair their bones, "
                                   "pick the transition, play and scrub the morph, capture what you see.")
    p.add_argument("scene", nargs="?", metavar="SCENE",
                   help="scene file (.scene.json) or a motion (.bvh, .glb[#Anim]) to open "
                        "(default: the built-in demo scene)")
    p.add_argument("--size", default="1280x720", metavar="WxH", help="window size (default 1280x720)")
    p.add_argument("--exit-after", type=int, default=None, metavar="N",
                   help="close after N frames (scripted use; the clock steps 1/60 s per frame)")
    p.add_argument("--screenshot", default=None, metavar="OUT.png",
                   help="with --exit-after: save the last frame of the window as a PNG")
    p.add_argument("--play", action="store_true", help="start playing at once")
    p.add_argument("--time", type=float, default=None, metavar="SECONDS",
                   help="start at this time of the timeline (e.g. inside the morph window)")
    p.add_argument("--headless", action="store_true",
                   help="draw the UI offscreen through EGL instead of opening a window")
    p.add_argument("--no-autosave", action="store_true", help="do not autosave the scene beside it")
    p.add_argument("--timing", action="store_true", help="print the median and worst frame time at exit")
    p.add_argument("--morph", choices=("surface", "dissolve"), default=None,
                   help="how the meshes morph: surface (one meta-mesh, the default where both characters "
                        "have meshes) or dissolve (the two meshes dithered); default: the scene's \"morph\" key")
    add_options(p, "the characters A,B (default: as the scene file says)")
    p.set_defaults(units=None, up=None)  # unset: the scene's own settings stand
    p.set_defaults(func=run)


def run(args) -> int:
    from .render import parse_size
    size = parse_size(args.size)
    if args.exit_after is not None and not 1 <= args.exit_after <= 10_000_000:
        raise InputError("--exit-after", f"{args.exit_after} frames is outside 1 .. 10000000")
    if args.screenshot is not None:
        from ..ui.window import screenshot_path
        screenshot_path(args.screenshot)
        if args.exit_after is None:
            raise InputError("--screenshot", "needs --exit-after N (the frame to save)")
    if args.scene is not None:
        check_scene_arg(args.scene)
    else:
        # An empty window shows nothing to a new user: open the built-in scene,
        # say so and how to open one's own (never autosaved into the install).
        from .demo import demo_scene
        args.scene = str(demo_scene())
        args.no_autosave = True
        print("morphplayer: no SCENE given: opening the built-in demo scene; open your own with "
              "morphplayer view FILE.scene.json (or a motion: FILE.bvh, FILE.glb#Animation)", file=sys.stderr)
    if args.time is not None and not (args.time >= 0 and args.time < 1e9):
        raise InputError("--time", f"{args.time} is not a time in seconds (0 or more)")
    autosave = None if args.no_autosave or args.exit_after is not None else 5.0
    timing = _print_timing if args.timing else None
    settings = character_settings(args)
    if args.morph is not None:
        settings = _with_morph(settings, args.morph)
    if args.headless:
        return run_headless(args.scene, size, args.exit_after or 1, args.screenshot, args.play, timing,
                            args.time, settings)
    from ..ui.window import run_window
    run_window(args.scene, size=size, exit_after=args.exit_after, screenshot=args.screenshot,
               autosave=autosave, play=args.play, report_timing=timing, start_time=args.time,
               on_open=settings)
    return 0


def character_settings(args):
    """A function applying ``--units``/``--up``/``--align-pose`` to the opened
    scene's characters through the panels (as a user would), or None."""
    units = per_input(args.units, 2, "--units")
    ups = per_input(args.up, 2, "--up")
    aligns = check_align(per_input(args.align_pose, 2, "--align-pose"))
    if all(v is None for v in units + ups + aligns):
        return None
    from ..core.units import parse_units, parse_up
    for v, parse, flag in [(u, parse_units, "--units") for u in units] + [(u, parse_up, "--up") for u in ups]:
        try:
            v is None or parse(v)
        except ValueError as e:
            raise InputError(flag, str(e)) from None

    def apply(app):
        from ..player import protocol
        for k, u, up, al in zip("ab", units, ups, aligns):
            p = protocol.placement_info(app.session, k)
            if p is not None and (u is not None or up is not None):
                if not app.panels["characters"].set_placement(k, u or p["units"], up or p["up"]):
                    raise InputError("--units" if u is not None else "--up", app.last_error or "cannot convert")
            if al is not None and protocol.align_info(app.session, k) is not None:
                if not app.panels["alignment"].set_align_pose(k, al):
                    raise InputError("--align-pose", app.last_error or "cannot use that pose")
    return apply


def _with_morph(settings, morph: str):
    """``settings`` (an on-open function or None) then the View > Morph choice."""
    def apply(app):
        if settings is not None:
            settings(app)
        app.panels["viewport"].morph = morph
    return apply


def check_scene_arg(scene) -> None:
    """Refuse a missing file before any window opens (one-line error, exit 2)."""
    from ..io.load import split_spec
    path, _ = split_spec(scene)
    if not path.exists():
        raise InputError(path, "no such file")


def run_headless(scene, size, frames, screenshot, play, timing, start_time=None, on_open=None) -> int:
    from ..ui.offscreen import OffscreenUI
    with OffscreenUI(size) as ui:
        if scene is not None:
            if not ui.app.open_scene(scene):   # the error is in the UI; on the command line, say it
                _raise_open_error(ui.app, scene)
            if on_open is not None:
                on_open(ui.app)
            if start_time is not None:
                ui.app.session.seek(start_time)
            if play:
                ui.app.session.play()
        ms = []
        for _ in range(frames):
            ui.step(1)
            ms.append(ui.app.last_frame_ms)
        if screenshot is not None:
            ui.screenshot(screenshot)
        if timing:
            timing(ms)
    return 0


def _raise_open_error(app, scene):
    e = app.last_exception
    raise e if isinstance(e, InputError) else InputError(scene, app.last_error or "cannot open")


def _print_timing(ms) -> None:
    import numpy as np
    a = np.asarray(ms[1:] if len(ms) > 1 else ms)
    print(f"frame time: median {np.median(a):.1f} ms, 95th percentile {np.percentile(a, 95):.1f} ms, "
          f"worst {a.max():.1f} ms over {len(a)} frames", file=sys.stderr)
