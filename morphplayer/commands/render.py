"""``morphplayer render SCENE -o DIR|OUT.mp4``: headless capture through EGL.

Exit status: 0 done; 1 frames differ from ``--golden`` (diff images
written); 2 bad input (including no usable EGL), one line on stderr.
"""
from __future__ import annotations

import re
import sys

from ..errors import InputError
from .character_options import add_options

MAX_SIDE = 16384


def parse_size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> ``(640, 360)``; InputError for anything else or out of range."""
    m = re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", text or "")
    if not m:
        raise InputError("--size", f"{text!r} is not WIDTHxHEIGHT (e.g. 640x360)")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise InputError("--size", f"image size {w}x{h} is outside 1x1 .. {MAX_SIDE}x{MAX_SIDE}")
    return w, h


def register(sub):
    p = sub.add_parser(
        "render", help="render a scene or motion headless (EGL) to PNG frames or an MP4",
        description="Render SCENE (a .scene.json file, or a motion such as Fox.glb#Walk or walk.bvh) "
                    "without a display, through EGL, to a folder of PNG frames or an MP4 file, with a "
                    "contact sheet of evenly spaced frames.  With --golden DIR each frame is compared "
                    "with DIR/frame_NNNNN.png (e.g. an earlier render with the same options): a frame "
                    "fails when more than 0.1% of its pixels differ by more than 12/255, the mean "
                    "difference exceeds 1e-3, or the mean colour of some 16x16 block is off by more "
                    "than 3/255; a diff image (golden | frame | difference) is written for each "
                    "failing frame and the exit status is 1.")
    p.add_argument("scene", metavar="SCENE", help="scene file (.scene.json) or motion (.bvh, .glb[#Anim])")
    p.add_argument("-o", "--output", required=True, metavar="DIR|OUT.mp4",
                   help="folder for frame_NNNNN.png files, or an .mp4 file")
    p.add_argument("--size", default="640x360", metavar="WxH", help="image size (default 640x360)")
    p.add_argument("--frames", type=int, default=None, metavar="N",
                   help="number of frames (default: one pass of the longest clip)")
    p.add_argument("--fps", type=float, default=None, metavar="F",
                   help="frames per second of the capture (default: the motion's; a glTF clip's "
                        "fitted rate is rounded, 29.65 -> 30)")
    p.add_argument("--golden", default=None, metavar="DIR", help="compare each frame with DIR/frame_NNNNN.png")
    p.add_argument("--aa", choices=("auto", "msaa", "fxaa", "none"), default="auto",
                   help="antialiasing: auto (default) is MSAA on a GPU and FXAA on a software "
                        "rasteriser such as llvmpipe, where MSAA costs as much as supersampling")
    p.add_argument("--samples", type=int, default=4, metavar="N", help="MSAA samples (default 4)")
    p.add_argument("--skinning", choices=("linear", "dual_quaternion"), default="linear",
                   help="vertex skinning: linear blend (default) or dual quaternion")
    p.add_argument("--morph", choices=("surface", "dissolve"), default=None,
                   help="how a morph scene's meshes morph: surface (one meta-mesh changing shape, the "
                        "default where both characters have meshes; linear skinning) or dissolve (the two "
                        "meshes dithered); default: the scene's \"morph\" key")
    p.add_argument("--no-contact-sheet", action="store_true", help="skip the contact sheet")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("--stats", action="store_true", help="print per-stage timings")
    add_options(p, "a motion SCENE (a scene file sets them per character)", align=False)
    p.set_defaults(func=run)


def morph_session(spec):
    """A player Session when ``spec`` is a scene file with two characters and
    a map (the morph), else None (characters play their own motions)."""
    if not str(spec).endswith(".json"):
        return None
    from ..io.scene import is_morph, read_scene
    from ..player.scene import load_session
    if not is_morph(read_scene(spec)):
        return None
    return load_session(spec)


def morph_choice(args, session) -> str:
    """``"surface"`` or ``"dissolve"`` for a morph Session: ``--morph``, else the
    scene's ``"morph"`` key, else surface where both characters have meshes
    (dissolve under dual-quaternion skinning, which the meta-mesh lacks)."""
    from ..io.scene import read_scene
    from ..render.session_frames import morph_kind
    choice, where = args.morph, "--morph"
    if choice is None:
        choice, where = read_scene(args.scene).morph, args.scene
    if choice == "surface" and args.skinning != "linear":
        raise InputError(where, "the surface morph skins linearly; use --morph dissolve with "
                                "--skinning dual_quaternion")
    try:
        kind = morph_kind(session, choice)
    except ValueError as e:
        raise InputError(where, str(e)) from None
    return "dissolve" if choice is None and args.skinning != "linear" else kind


def run(args) -> int:
    from ..render.capture import render_scene
    from ..player.clip_session import ClipSession, load_clip_scene, scene_from_session
    from ..render.scene import place_characters

    size = parse_size(args.size)
    if args.frames is not None and not 1 <= args.frames <= 1_000_000:
        raise InputError("--frames", f"frame count {args.frames} is outside 1 .. 1000000")
    if args.samples < 0 or args.samples > 64:
        raise InputError("--samples", f"{args.samples} MSAA samples is outside 0 .. 64")
    frame_fn = duration = sheet = meta = None
    session = morph_session(args.scene)
    if session is None:
        scene = ClipSession(load_clip_scene(args.scene, place_characters, args.units, args.up), place_characters)
    else:
        scene = scene_from_session(session, args.scene, place_characters)   # its assets are loaded already
        # Two characters and a map: render the morph the player shows, and
        # let the contact sheet tell its story: 2 frames before the window,
        # 8 through it, 2 after.
        from ..render.session_frames import session_frame_fn, session_meta_mesh, sheet_times
        kind = morph_choice(args, session)
        if kind == "surface":
            meta = session_meta_mesh(session).mesh   # cached on disk per pair and map
        frame_fn, duration = session_frame_fn(session, kind), session.duration
        sheet = sheet_times(session)
    res = render_scene(scene, args.output, size=size, frames=args.frames, fps=args.fps,
                       golden=args.golden, samples=args.samples, progress=not args.quiet,
                       contact_sheet=not args.no_contact_sheet, aa=args.aa,
                       skinning=args.skinning, frame_fn=frame_fn, duration=duration,
                       sheet_times=sheet, meta_mesh=meta)
    if args.stats:
        print(res.stats.summary(), file=sys.stderr)
    if res.golden_failures:
        worst = res.golden_failures[0]
        print(f"morphplayer: {len(res.golden_failures)} of {res.stats.frames} frames differ from the "
              f"golden images in {args.golden} (first: frame {worst[0]}: {worst[1]}); "
              f"diff images in {res.diff_dir}", file=sys.stderr)
        return 1
    return 0
