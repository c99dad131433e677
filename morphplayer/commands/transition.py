"""``morphplayer transition A B --map MAP.json [--at auto|FA:FB] [--length SEC]
[--curve NAME] [--time-warp] [--blend crossfade|inertialize] -o OUT.bvh``: the
morph from A to B as a BVH.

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
next to a man in CMU units); OUT.bvh is written in A's units and up axis.
``--align-pose``: the poses A and B align on (default: the map's, else rest).

Bad input -- files, a map that does not fit or makes the meta-skeleton
ambiguous, a window longer than either clip or running past one's end,
frames out of range -- is one line on stderr and exit status 2, with no
output file written.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..core.transition_plan import CURVES
from .character_options import add_options, check_align, notes_clause, per_input, placement_note


DEFAULT_LENGTH = 1.5  # seconds: the window a walk-to-walk morph reads well at


def register(sub):
    p = sub.add_parser(
        "transition", help="morph motion A into motion B (different skeletons) and write the meta-skeleton BVH",
        description="Blend clip A into clip B through MAP.json over a window of --length seconds: the "
                    "meta-skeleton (union of both skeletons) morphs from A's figure to B's while it moves. "
                    "Writes OUT.bvh and OUT.report.json (DESIGN.md).")
    p.add_argument("a", metavar="A", help="motion to start from: FILE.bvh or FILE.glb[#Animation]")
    p.add_argument("b", metavar="B", help="motion to end with: FILE.bvh or FILE.glb[#Animation]")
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
    p.add_argument("-o", "--output", required=True, metavar="OUT.bvh", help="output BVH file")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    add_options(p, "A,B")
    p.set_defaults(func=run)


def _r(x, nd=9):
    return None if x is None else round(float(x), nd)


def run(args) -> int:
    import numpy as np

    from ..core.motion import Motion
    from ..core.motion_match import WindowError
    from ..errors import InputError, atomic_write
    from ..io.bvh import format_bvh
    from ..core.units import into_file_frame
    from ..io.load import load_placed, split_spec
    from ..io.mapfile import read_mapfile
    from ..core.inertialize import BLENDS
    from ..player.session import Character, Session, TransitionSettings, parse_at

    out = Path(args.output)
    if out.suffix.lower() != ".bvh":
        raise InputError(out, f"output must be a .bvh file, not {out.suffix or '(no suffix)'}")
    report_path = out.with_name(out.stem + ".report.json")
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
    (ma, _, place_a), (mb, _, place_b) = (load_placed(s, u, up) for s, u, up in
                                          ((args.a, units[0], ups[0]), (args.b, units[1], ups[1])))
    pa, pb = split_spec(args.a)[0], split_spec(args.b)[0]
    mapping = read_mapfile(args.map)
    if args.length is None:
        # A game clip is often shorter than the default window (a 1.25 s walk
        # cycle): fit the window in both clips rather than refuse the defaults.
        L = min(DEFAULT_LENGTH, 0.75 * min(ma.duration, mb.duration))
        if L < DEFAULT_LENGTH:
            print(f"morphplayer: a window of {L:.3g} s (three quarters of the shorter clip; "
                  f"--length sets it)", file=sys.stderr)
    else:
        L = float(args.length)
    # Checked here, before the Session, so that each message names the file.
    for m, p, side in ((ma, pa, "A"), (mb, pb, "B")):
        if L > m.duration + 1e-9:
            raise InputError(p, f"the window ({L:g} s) is longer than {side} ({m.duration:g} s, "
                                f"{m.num_frames} frames); use a shorter --length")
    if at != "auto":
        for f, m, p, side in ((at[0], ma, pa, "A"), (at[1], mb, pb, "B")):
            if not (0 <= f <= m.num_frames - 1) or f != int(f):
                raise InputError(p, f"--at frame {f:g} is not a frame of {side} (0..{m.num_frames - 1})")
    # The player's own Session builds the morph (map binding, meta-skeleton,
    # matching, plan, rig), so the file holds what `view` shows for the same
    # settings with both clips clamped (an export has an end).
    chars = []
    for m, place, align, p, side in ((ma, place_a, aligns[0], pa, "a"), (mb, place_b, aligns[1], pb, "b")):
        try:
            chars.append(Character(m, None, False, side, place, align))
        except ValueError as e:
            raise InputError(p, f"--align-pose: {e}") from None
    try:
        session = Session(chars[0], chars[1], mapping,
                          TransitionSettings(at, L, args.curve, bool(args.time_warp), args.blend),
                          path=args.map, fit_map=True)
    except WindowError as e:  # --at auto: no window fits (time warp can stretch it past a clip)
        raise InputError((pa, pb)[e.side], f"{e}; use a shorter --length") from None
    meta, plan, rig = session.meta, session.plan, session.rig
    cost = session.matches.best.cost if at == "auto" else None
    if args.time_warp and plan.periods is None:
        import warnings
        which = " and ".join(s for s, p in zip("AB", session.periods) if p is None)
        warnings.warn(f"no gait cycle found in {which}; --time-warp ignored")
    for t0, t1, m, p, side in ((plan.a_start, plan.a_end, ma, pa, "A"), (plan.b_start, plan.b_end, mb, pb, "B")):
        if t1 > m.duration + 1e-6:
            raise InputError(p, f"the window from {side}'s frame {t0 * m.fps:g} ({t0:.3f} s) runs past its end "
                                f"({m.duration:.3f} s); pick an earlier frame or a shorter --length")

    fps = ma.fps
    total = plan.end + max(0.0, mb.duration - plan.b_end)
    n = int(math.floor(total * fps + 1e-6)) + 1
    t = np.arange(n) / fps
    ta, tb, w = plan.times(t)
    inert = session.inertial
    lr, root, lp = [], [], []
    for s in range(0, n, 4096):  # bounded memory for long clips
        if inert is None:
            r = rig.pose(ta[s:s + 4096], tb[s:s + 4096], w[s:s + 4096])
        else:
            r = inert.pose(t[s:s + 4096])
        lr.append(r[0]); root.append(r[1]); lp.append(r[2])
    a_used = w < 1.0
    if inert is not None:
        w = inert.weight(t)
        a_used = t <= plan.start + 1e-12
    motion = Motion(meta.skeleton, fps, np.concatenate(lr), np.concatenate(root), np.concatenate(lp),
                    f"{ma.name or pa.stem} -> {mb.name or pb.stem}")
    sa, sb = rig.sample_times(ta, tb)
    eps = 1e-9
    inside = np.nonzero((t >= plan.start - eps) & (t <= plan.end + eps))[0]
    report = {
        "joints": meta.joint_names(),
        "window": {"start": int(inside[0]) if inside.size else None, "end": int(inside[-1]) if inside.size else None},
        "frame_time": _r(1.0 / fps, 12),
        "a_time": [_r(x) if used else None for x, used in zip(sa.tolist(), a_used.tolist())],
        "b_time": [_r(x) if wk > 0.0 else None for x, wk in zip(sb.tolist(), w.tolist())],
        "weights": [_r(x) for x in w.tolist()],
    }
    if args.blend != "crossfade":  # a crossfade's report stays as it was
        report["blend"] = args.blend
    text = format_bvh(into_file_frame(motion, place_a))  # A's units and up axis
    rep = json.dumps(report, indent=1) + "\n"
    wrote_report = False
    try:
        with atomic_write(out, "w") as f:
            f.write(text)
            with atomic_write(report_path, "w") as g:
                g.write(rep)
            wrote_report = True
    except BaseException:
        if wrote_report:  # the BVH did not make it: no half of the pair either
            report_path.unlink(missing_ok=True)
        raise
    if not args.quiet:
        notes = [n for n in (placement_note("A", args.a, place_a), placement_note("B", args.b, place_b)) if n]
        notes += [f"{side} aligns on {c.align_note}" for side, c in zip("AB", session.characters)
                  if c.align_frame is not None]
        how = f"auto, cost {cost:.4g}" if cost is not None else "manual"
        if args.blend != "crossfade":
            how += f", {args.blend}"
        print(f"morphplayer: wrote {out} ({n} frames, {meta.num_joints} meta joints; window frames "
              f"{report['window']['start']}..{report['window']['end']}, A {plan.a_start:.3f} s -> "
              f"B {plan.b_start:.3f} s ({how})) and {report_path.name}{notes_clause(notes)}", file=sys.stderr)
    return 0
