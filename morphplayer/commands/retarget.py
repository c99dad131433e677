"""``morphplayer retarget MOTION --onto TARGET --map MAP.json -o OUT.bvh|OUT.glb|OUT.gltf``.

MOTION and TARGET are motion/skeleton arguments (``.bvh``, or ``.glb``/``.gltf``
with an optional ``#Animation``); TARGET's skeleton is its motion's.  OUT.bvh
holds the target skeleton exactly (names, hierarchy, offsets, its channel
layout where it has one) with MOTION's frame count and frame time.  OUT.glb is
TARGET (a glTF) with the retargeted clip added as a new animation, every
buffer and image embedded (it opens wherever it is copied); OUT.gltf is the
same as one JSON file (its buffer a data: URI).  A BVH target has no mesh or
nodes to add it to, so glTF output is refused for
it (exit 2) before anything is computed.  Long clips are retargeted in
chunks, with progress on stderr.  Bad input: one line on stderr, exit 2, no
output file.

``--units``/``--up`` (:mod:`.character_options`): both inputs are converted
into Y up, metres (so the hip-height scale compares true sizes); the output
is written back in TARGET's own units and axes, on its own skeleton (its
offsets and rest pose exactly).  ``--align-pose``: the poses the two
skeletons are aligned on (default: the map's, else the rest poses).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .character_options import add_options, check_align, notes_clause, per_input, placement_note

CHUNK = 100_000  # frames per progress step; chunks are exact (constants come from the whole clip)


def register(sub):
    p = sub.add_parser(
        "retarget", help="transfer a motion onto another skeleton through a joint map",
        description="Retarget MOTION onto TARGET's skeleton through MAP.json (pairs of [source joint, "
                    "target joint], as `morphplayer map suggest` writes) and write OUT.bvh, or OUT.glb / OUT.gltf = TARGET's glTF "
                    "with the clip added as an animation (self-contained: buffers and images embedded).")
    p.add_argument("motion", metavar="MOTION", help="source motion: FILE.bvh or FILE.glb[#Animation]")
    p.add_argument("--onto", required=True, metavar="TARGET",
                   help="target skeleton: FILE.bvh or FILE.glb[#Animation]")
    p.add_argument("--map", required=True, metavar="MAP.json", help="joint mapping file")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.bvh, OUT.glb or OUT.gltf")
    p.add_argument("--name", help="name of the animation added to OUT.glb/.gltf (default: the source clip's name)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    add_options(p, "MOTION,TARGET")
    p.set_defaults(func=run)


def _progress(args, msg):
    if not args.quiet:
        print(f"morphplayer: {msg}", file=sys.stderr, flush=True)


def run(args) -> int:
    import numpy as np

    from ..core.correspondence import bind_either_way, bind_mapping
    from ..core.motion import Motion
    from ..core.pose_choice import choose_align_pose
    from ..core.retarget import build_retargeter
    from ..core.units import from_canonical
    from ..errors import InputError, check_output_path, refuse_overwriting
    from ..io.load import is_gltf, load_placed, split_spec
    from ..io.mapfile import read_mapfile

    out = Path(args.output)
    kind = out.suffix.lower()
    if kind not in (".bvh", ".glb", ".gltf"):
        raise InputError(out, f"output must be .bvh, .glb or .gltf, not {kind or '(no suffix)'}")
    tpath, _ = split_spec(args.onto)
    check_output_path(out)
    # Never overwrite what is being read: the source motion, the map, or a BVH
    # target (a .glb target may be extended in place: its clips are kept).
    refuse_overwriting(out, [split_spec(args.motion)[0], args.map], "input")
    if kind == ".bvh":
        refuse_overwriting(out, [tpath], "target")
    target_is_gltf = is_gltf(tpath)
    if kind in (".glb", ".gltf") and not target_is_gltf:
        raise InputError(tpath, "OUT.glb adds the clip to the target's glTF, but the target is not glTF "
                                "(write OUT.bvh, or retarget --onto a .glb)")

    units = per_input(args.units, 2, "--units")
    ups = per_input(args.up, 2, "--up")
    aligns = check_align(per_input(args.align_pose, 2, "--align-pose"))
    # InputError naming the file for any bad motion (and a bad #Animation)
    src, _, src_place = load_placed(args.motion, units[0], ups[0])
    tgt, asset, tgt_place = load_placed(args.onto, units[1], ups[1])
    # Said once the output is written: bad input gets one line, nothing else.
    notes = [n for n in (placement_note("MOTION", args.motion, src_place),
                         placement_note("TARGET", args.onto, tgt_place)) if n]
    if not (np.all(np.isfinite(src.local_rot)) and np.all(np.isfinite(src.root_pos))):
        raise InputError(split_spec(args.motion)[0], "motion holds NaN or infinite values")
    mapping = read_mapfile(args.map)
    # A map written the other way round ([target, source]) that binds once
    # reversed says unambiguously which joints correspond: use it reversed,
    # and say so.  A map bad both ways keeps its own error.
    bound, side = bind_either_way(mapping, src.skeleton, tgt.skeleton, flip="map")
    if side == "target":
        mapping = bound.mapping
        _progress(args, f"{args.map}: the map's columns are [target, source]; using it reversed")
    # Alignment poses: the command line's, else the map's, else the rest poses.
    from_map = dict(mapping.align_pose or {})
    posed = []
    for m, setting, role, spec in ((src, aligns[0], "source", args.motion), (tgt, aligns[1], "target", args.onto)):
        setting = setting if setting is not None else from_map.get(role, "rest")
        try:
            m2, frame, note = choose_align_pose(m, setting)
        except ValueError as e:
            raise InputError(split_spec(spec)[0], f"--align-pose: {e}") from None
        if frame is not None:
            notes.append(f"{role} {split_spec(spec)[0].name} aligns on {note}")
        posed.append(m2)
    if posed[0] is not src or posed[1] is not tgt:
        src, tgt = posed
        bound = bind_mapping(mapping, src.skeleton, tgt.skeleton)  # same names: binds as before
    tgt_skel = tgt.skeleton

    F = src.num_frames
    t0 = time.perf_counter()
    r = build_retargeter(bound, src)
    if F > CHUNK:
        parts = []
        for a in range(0, F, CHUNK):
            b = min(F, a + CHUNK)
            parts.append(r.pose(src.local_rot[a:b], src.root_pos[a:b],
                                None if src.local_pos is None else src.local_pos[a:b]))
            _progress(args, f"retarget: {b}/{F} frames ({100 * b // F}%)")
        lr, rp = (np.concatenate([p[k] for p in parts]) for k in (0, 1))
        lp = None if parts[0][2] is None else np.concatenate([p[2] for p in parts])
    else:
        lr, rp, lp = r.pose(src.local_rot, src.root_pos, src.local_pos)
    # Back into TARGET's own frame and skeleton: its units, axes, offsets, rest pose.
    motion = from_canonical(Motion(tgt_skel, src.fps, lr, rp, lp, src.name), tgt_place)
    tgt_skel = motion.skeleton
    dt = time.perf_counter() - t0
    if F > CHUNK:
        _progress(args, f"writing {out}")
    if kind == ".bvh":
        from ..io.bvh import write_bvh
        write_bvh(out, motion)
        what = f"{F} frames"
    else:
        from ..io.gltf_append import append_animation
        name = append_animation(tpath, out, motion, asset.joint_nodes, args.name or src.name or "retargeted")
        what = f"animation {name!r}, {F} frames"
    # A glTF's own animations come first, so name the new one for viewing.
    play = f"; play it: morphplayer view {out}" + (f"#{name}" if kind != ".bvh" else "")
    _progress(args, f"wrote {out}: {what} on {tgt_skel.num_joints} joints "
                    f"(hip-height scale {r.scale:.4g}, retargeted in {dt * 1e3:.0f} ms){notes_clause(notes)}{play}")
    return 0
