"""``morphplayer transition A B --map MAP.json [--at auto|FA:FB] [--length SEC]
[--curve NAME] [--time-warp] [--blend crossfade|inertialize] -o OUT.bvh|OUT.glb|OUT.fbx``:
the morph from A to B as a BVH, or as a GLB (the same meta-skeleton and
animation in metres, Y up, as glTF declares; the meta-mesh is not written),
or as an FBX: that GLB written by Blender (:func:`morphplayer.io.fbx.write_fbx`)
as one take in which the meta-skeleton and both meshes' skins play together
(without Blender the run stops before computing, one line, exit 2).

OUT.bvh holds the meta-skeleton (:mod:`morphplayer.core.meta_skeleton`) at
A's frame time: A's frames up to the window, the window (both clips blended,
the figure morphing), then B's frames to its end, re-aligned by one rigid
transform about the vertical axis.  Joints whose bone changes length carry six
channels (their translation), the others three; the root six.  Beside it
``OUT.report.json`` (DESIGN.md)::

    {"joints": [{"name", "a", "b"}], "window": {"start", "end"},
     "frame_time": dt, "a_time": [...], "b_time": [...], "weights": [...],
     "blend": "inertialize"}

``a``/``b`` name the joint in A / B (null where it has none); ``window`` holds
the first and last OUT frame inside the window; ``a_time[k]``/``b_time[k]``
are the clip times (seconds) sampled for OUT frame k, null where that clip
is not shown (weight 1 / 0); ``weights[k]`` is the morph weight ``w``.

``--blend`` (``crossfade``, the default, the paper's): both clips are sampled
through the window and blended by ``w``.  ``inertialize``
(:mod:`morphplayer.core.inertialize`): B from the window's first frame on,
the offset from where A was decaying to zero by the window's end; A is not
sampled after the switch (``a_time`` null), ``weights`` is the figure's
shape weight and ``--curve`` is unused; the report then ends with
``"blend": "inertialize"`` (a crossfade's report has no ``blend``).

``--at auto`` (default) picks the best-matching frames
(:mod:`morphplayer.core.motion_match`) among the windows that fit both
clips (with ``--time-warp``, the warped spans); ``FA:FB`` opens the window
at A's frame FA and B's frame FB.  The map may run A -> B or B -> A.

``--units``/``--up`` (:mod:`.character_options`): both clips are converted
into Y up, metres, so the morph blends true sizes (a dog in centimetres
next to a man in CMU units); OUT.bvh is written in A's units and up axis,
OUT.glb in metres, Y up, with each glTF input's mesh skinned as the player
skins it (:mod:`morphplayer.io.gltf_transition`: one skinned mesh a side,
shown while its side dominates, ``w < 1/2`` for A).
``--align-pose``: the poses A and B align on (default: the map's, else rest).

Joint limits (:mod:`morphplayer.core.morph_limits`): inside the window each
meta joint is held softly to what the two figures do in their own clips
(plus a margin), as the player does; frames outside the window are the clips
themselves.  ``--no-limits`` gives the paper's pure blend.
Foot contacts (:mod:`morphplayer.core.morph_contacts`), on by default: the
morph's meta-skeleton clip has its feet planted, inside the window, over the
frames A's feet are down (while the morph weight is under 1/2) and B's (from
there on), so the blend does not make them slide; the plants fade in and out
with the window (at its ends the blend is A or B itself), so frames outside it
are A's and B's as they are; the player does the same (its *contacts*
checkbox).
``--no-contacts`` writes the morph as blended.  The report is the same
either way.

Bad input -- files, a map that does not fit or makes the meta-skeleton
ambiguous, a window longer than either clip or running past one's end,
frames out of range -- is one line on stderr and exit status 2, with no
output file written.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from ..core.morph.plan import CURVES
from .character_options import add_options, check_align, notes_clause, per_input, placement_note


def register(sub):
    p = sub.add_parser(
        "transition", help="morph motion A into motion B (different skeletons) and write the meta-skeleton BVH",
        description="Blend clip A into clip B through MAP.json over a window of --length seconds: the "
                    "meta-skeleton (union of both skeletons) morphs from A's figure to B's while it moves. "
                    "Writes OUT.bvh (or OUT.glb, or OUT.fbx through Blender) and OUT.report.json (the window, the "
                    "frames and the blend used).")
    p.add_argument("a", metavar="A", help="motion to start from: FILE.bvh, FILE.glb[#Animation] or FILE.fbx[#Take]")
    p.add_argument("b", metavar="B", help="motion to end with: FILE.bvh, FILE.glb[#Animation] or FILE.fbx[#Take]")
    p.add_argument("--map", required=True, metavar="MAP.json", help="joint mapping file (A -> B or B -> A)")
    p.add_argument("--at", default="auto", metavar="auto|FA:FB",
                   help="where the window opens: 'auto' (best match, default) or frames FA:FB of A and B")
    p.add_argument("--length", type=float, default=None, metavar="SEC",
                   help="window length in seconds (default 1.5, or three quarters of the shorter clip when "
                        "that is shorter)")
    p.add_argument("--curve", default="smoothstep", choices=list(CURVES),
                   help="weight curve (smoothstep)")
    p.add_argument("--time-warp", action="store_true",
                   help="lock the two gait cycles through the window (rates eased from A's to B's cadence)")
    p.add_argument("--blend", default="crossfade", metavar="crossfade|inertialize",
                   help="crossfade both clips (default) or switch to B and decay the offset (inertialize)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.bvh|OUT.glb|OUT.fbx",
                   help="output: BVH in A's units and axes, or GLB (metres, Y up: the meta-skeleton, its "
                        "animation and both glTF inputs' meshes), or FBX (the same GLB through Blender)")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    p.add_argument("--no-limits", action="store_true",
                   help="no joint limits in the window: the paper's pure blend (default: limits derived from "
                        "both clips, applied softly)")
    p.add_argument("--no-contacts", action="store_true",
                   help="do not plant the morph's feet over A's and B's foot contacts (default: planted)")
    add_options(p, "A,B")
    p.set_defaults(func=run)


def _plant(session, motion, report):
    """The morph planted over A's and B's contacts (module doc)."""
    import numpy as np

    from ..core.morph_contacts import plant_morph
    nan = lambda xs: np.array([np.nan if x is None else x for x in xs], np.float64)  # noqa: E731
    win = report["window"]
    if win["start"] is None:
        return motion
    return plant_morph(motion, session.meta, session.a.motion, session.b.motion, nan(report["a_time"]),
                       nan(report["b_time"]), np.array(report["weights"], np.float64),
                       window=(win["start"], win["end"])).motion


def run(args) -> int:
    from ..core.motion_match import WindowError
    from ..errors import InputError, atomic_write, check_output_path, refuse_overwriting
    from ..io.bvh import format_bvh
    from ..core.units import into_file_frame
    from ..io.load import load_placed, split_spec
    from ..io.mapfile import read_mapfile
    from ..core.inertialize import BLENDS
    from ..player.export import DEFAULT_LENGTH, bake, check_frames, check_length, format_report, window_length
    from ..player.session import Character, Session, TransitionSettings, parse_at

    out = Path(args.output)
    if out.suffix.lower() not in (".bvh", ".glb", ".fbx"):
        raise InputError(out, f"output must be a .bvh, .glb or .fbx file, not {out.suffix or '(no suffix)'}")
    report_path = out.with_name(out.stem + ".report.json")
    check_output_path(out)
    refuse_overwriting(out, [split_spec(args.a)[0], split_spec(args.b)[0], args.map], "input")
    refuse_overwriting(report_path, [split_spec(args.a)[0], split_spec(args.b)[0], args.map], "input")
    if out.suffix.lower() == ".fbx":
        from ..io.fbx import check_blender
        check_blender(out)  # before the work: without Blender nothing could be written
    if args.length is not None and not (math.isfinite(args.length) and args.length > 0):
        raise InputError("--length", f"must be a positive number of seconds, not {args.length:g}")
    if args.blend not in BLENDS:
        raise InputError("--blend", f"must be one of {', '.join(BLENDS)}, not {args.blend!r}")
    try:
        at = parse_at(args.at)
    except ValueError as e:
        raise InputError("--at", str(e).replace("--at must", "must").replace("--at frames must", "frames must")) from None

    units = per_input(args.units, 2, "--units")
    ups = per_input(args.up, 2, "--up")
    aligns = check_align(per_input(args.align_pose, 2, "--align-pose"))
    (ma, asset_a, place_a), (mb, asset_b, place_b) = (load_placed(s, u, up) for s, u, up in
                                                      ((args.a, units[0], ups[0]), (args.b, units[1], ups[1])))
    paths = split_spec(args.a)[0], split_spec(args.b)[0]
    mapping = read_mapfile(args.map)
    L = window_length(ma, mb, args.length)
    if args.length is None and L < DEFAULT_LENGTH:
        print(f"morphplayer: a window of {L:.3g} s (three quarters of the shorter clip; "
              f"--length sets it)", file=sys.stderr)
    # Checked before the Session, so that each message names the file.
    try:
        check_length(ma, mb, L)
    except WindowError as e:
        raise InputError(paths[e.side], f"{e}; use a shorter --length") from None
    try:
        check_frames(ma, mb, at)
    except WindowError as e:
        raise InputError(paths[e.side], f"--at {e}") from None
    # The player's own Session builds the morph (map binding, meta-skeleton,
    # matching, plan, rig), so the file holds what `view` shows for the same
    # settings with both clips clamped (an export has an end).
    chars = []
    glb = out.suffix.lower() in (".glb", ".fbx")
    for m, place, align, p, side, asset in zip((ma, mb), (place_a, place_b), aligns, paths, "ab",
                                                (asset_a, asset_b)):
        # A GLB carries the meshes too (io/gltf_transition.py): the session skins them.
        mesh = asset.mesh if glb and asset is not None else None
        try:
            from ..core.units import transform_mesh
            chars.append(Character(m, transform_mesh(mesh, place), False, side, place, align, mesh))
        except ValueError as e:
            raise InputError(p, f"--align-pose: {e}") from None
    try:
        session = Session(chars[0], chars[1], mapping,
                          TransitionSettings(at, L, args.curve, bool(args.time_warp), args.blend),
                          path=args.map, fit_map=True)
    except WindowError as e:  # --at auto: no window fits (time warp can stretch it past a clip)
        raise InputError(paths[e.side], f"{e}; use a shorter --length") from None
    cost = session.matches.best.cost if at == "auto" else None
    if args.time_warp and session.plan.periods is None:
        import warnings
        which = " and ".join(s for s, p in zip("AB", session.periods) if p is None)
        warnings.warn(f"no gait cycle found in {which}; --time-warp ignored")
    if args.no_limits:  # else the window is held to the joint limits (bake, as the player draws it)
        session.set_limits(False)
    try:
        baked = bake(session, f"{ma.name or paths[0].stem} -> {mb.name or paths[1].stem}")
    except WindowError as e:
        raise InputError(paths[e.side], f"{e}; pick an earlier frame or a shorter --length") from None
    report = baked.report
    held = list(baked.held)
    motion = baked.motion
    if not args.no_contacts:
        motion = _plant(session, motion, report)
    if glb:
        # glTF says metres and Y up: the session's own frame, written as it is:
        # the meta-skeleton, its animation and both meshes, skinned as the player does.
        import numpy as np

        from ..io.gltf_transition import mesh_extra
        from ..io.gltf_write import glb_bytes
        frames = [session.evaluate(t) for t in np.arange(motion.num_frames) / motion.fps]
        w = np.array([f.w for f in frames])
        sides = [(c.mesh, np.stack([f.characters[s].skin for f in frames]) if c.mesh is not None else None,
                  w < 0.5 if s == 0 else w >= 0.5) for s, c in enumerate(session.characters)]
        data, mode = glb_bytes(motion.skeleton, {motion.name or "transition": motion}, name=out.stem,
                               extra=mesh_extra(sides)), "wb"
        if out.suffix.lower() == ".fbx":  # Blender writes it from that GLB: one take, every rig in it
            from ..io.fbx import fbx_bytes
            data = fbx_bytes(data, out, motion.fps, motion.name or "transition")
    else:
        data, mode = format_bvh(into_file_frame(motion, place_a)), "w"  # A's units and up axis
    rep = format_report(report)
    wrote_report = False
    try:
        with atomic_write(out, mode) as f:
            f.write(data)
            with atomic_write(report_path, "w") as g:
                g.write(rep)
            wrote_report = True
    except BaseException:
        if wrote_report:  # the BVH did not make it: no half of the pair either
            report_path.unlink(missing_ok=True)
        raise
    if not args.quiet:
        plan, meta = session.plan, session.meta
        notes = [n for n in (placement_note("A", args.a, place_a), placement_note("B", args.b, place_b)) if n]
        notes += [f"{side} aligns on {c.align_note}" for side, c in zip("AB", session.characters)
                  if c.align_frame is not None]
        how = f"auto, cost {cost:.4g}" if cost is not None else "manual"
        if args.blend != "crossfade":
            how += f", {args.blend}"
        print(f"morphplayer: wrote {out} ({baked.num_frames} frames, {meta.num_joints} meta joints; window frames "
              f"{report['window']['start']}..{report['window']['end']}, A {plan.a_start:.3f} s -> "
              f"B {plan.b_start:.3f} s ({how})) and {report_path.name}{notes_clause(notes)}", file=sys.stderr)
        if held:
            print(f"morphplayer: limits held {len(held)} meta joints in the window ({', '.join(held[:6])}"
                  f"{' ...' if len(held) > 6 else ''}; --no-limits: none)", file=sys.stderr)
    return 0
