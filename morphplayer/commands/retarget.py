"""``morphplayer retarget MOTION --onto TARGET --map MAP.json -o OUT.bvh|OUT.glb|OUT.gltf|OUT.fbx``.

MOTION and TARGET are motion/skeleton arguments (``.bvh``, or ``.glb``/``.gltf``/
``.fbx`` with an optional ``#Animation``); TARGET's skeleton is its motion's.  OUT.bvh
holds the target skeleton exactly (names, hierarchy, offsets, its channel
layout where it has one) with MOTION's frame count and frame time.  OUT.glb is
TARGET (a glTF) with the retargeted clip added as a new animation, every
buffer and image embedded (it opens wherever it is copied); OUT.gltf is the
same as one JSON file (its buffer a data: URI).  OUT.fbx is that GLB
written as FBX by Blender (:func:`morphplayer.io.fbx.write_fbx`: every clip
a take, baked at MOTION's frame rate rounded to a whole one; without Blender
the run stops before computing, one line, exit 2).  An FBX TARGET is its
cached GLB conversion (:mod:`morphplayer.io.fbx`) for all three.  A BVH
target has no mesh or nodes to add it to, so glTF and FBX output are refused
for it (exit 2) before anything is computed.  Morph targets: where MOTION's clip
animates its mesh's targets, the new clip carries their weights onto
TARGET's targets of the same names, else by index when the counts agree
(:mod:`morphplayer.core.morph_transfer`); a mismatch is one warning line,
and the clip is written without weights.  Long clips are retargeted in
chunks, with progress on stderr.  Bad input: one line on stderr, exit 2, no
output file.

``--units``/``--up`` (:mod:`.character_options`): both inputs are converted
into Y up, metres (so the hip-height scale compares true sizes); the output
is written back in TARGET's own units and axes, on its own skeleton (its
offsets and rest pose exactly).  ``--align-pose``: the poses the two
skeletons are aligned on (default: the map's, else the rest poses).

Joint limits (:mod:`morphplayer.core.joint_limits`), a step after the
transfer: on by default where TARGET's limits are known -- derived from its
own clips (a glTF's every animation, a BVH's clip; the range they use plus a
soft margin) for its knees and elbows (``--limits all``: every joint; see
:data:`~morphplayer.core.joint_limits_derive.SCOPES` for why not by default)
and the map's ``limits`` entry (:mod:`morphplayer.io.map_limits`).
A rotation past its range approaches range + margin smoothly; the joints that
went past are listed on stderr (name, frames, how far past).  ``--no-limits``
gives the paper's pure transfer.
Foot contacts (:mod:`morphplayer.core.foot_plant`), on by default: after the
transfer (and after joint limits, where those apply), the target's feet, toes,
paws and floor-touching hands are planted over the frames its source's are,
in the canonical frame, before the output goes back to TARGET's units.
``--no-contacts`` turns it off (the pure transfer, as before contacts
existed); ``--contact-joints A,B``: only those source joints are contacts
(each must be a joint of MOTION's skeleton and one of its effectors; else
one line, exit 2).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .character_options import add_options, check_align, notes_clause, per_input, placement_note

from ..io.retarget_run import CHUNK  # frames per progress step


def register(sub):
    p = sub.add_parser(
        "retarget", help="transfer a motion onto another skeleton through a joint map",
        description="Retarget MOTION onto TARGET's skeleton through MAP.json (pairs of [source joint, "
                    "target joint], as `morphplayer map suggest` writes) and write OUT.bvh, or OUT.glb / OUT.gltf = TARGET's glTF "
                    "with the clip added as an animation (self-contained: buffers and images embedded), or "
                    "OUT.fbx = the same through Blender (bpy).")
    p.add_argument("motion", metavar="MOTION", help="source motion: FILE.bvh, FILE.glb[#Animation] or FILE.fbx[#Take]")
    p.add_argument("--onto", required=True, metavar="TARGET",
                   help="target skeleton: FILE.bvh, FILE.glb[#Animation] or FILE.fbx[#Take]")
    p.add_argument("--map", required=True, metavar="MAP.json", help="joint mapping file")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.bvh, OUT.glb, OUT.gltf or OUT.fbx")
    p.add_argument("--name", help="name of the animation added to OUT.glb/.gltf/.fbx (default: the source clip's name)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    p.add_argument("--limits", choices=("hinges", "all"), default="hinges",
                   help="which joints TARGET's own clips limit: hinges (default: knees and elbows keep the "
                        "straight end of their range and do not bend sideways) or all (every joint held to "
                        "the range its clips use); the map's \"limits\" apply either way")
    p.add_argument("--no-limits", action="store_true",
                   help="no joint limits: the pure transfer (default: limits derived from TARGET's own clips "
                        "and the map's \"limits\", applied softly)")
    p.add_argument("--no-contacts", action="store_true",
                   help="do not plant the target's feet over the source's foot contacts (default: planted)")
    p.add_argument("--contact-joints", metavar="J[,J]",
                   help="source joints used as contacts (default: every foot, toe, paw and hand the body "
                        "reading finds)")
    add_options(p, "MOTION,TARGET")
    p.set_defaults(func=run)


def _progress(args, msg):
    if not args.quiet:
        print(f"morphplayer: {msg}", file=sys.stderr, flush=True)


def contact_joints(spec, skel, where):
    """``--contact-joints A,B`` -> source joint indices; a name not in ``skel``
    is an InputError naming ``where`` (the motion file)."""
    from ..errors import InputError
    names = [n.strip() for n in str(spec).split(",") if n.strip()]
    if not names:
        raise InputError(where, "--contact-joints: no joint named")
    out = []
    for n in names:
        if n not in skel.index:
            try:
                skel.joint(n)
            except KeyError as e:
                raise InputError(where, f"--contact-joints: {e.args[0]} in the skeleton") from None
        out.append(skel.index[n])
    return out


def _contact_only(args, src):
    """``--contact-joints`` as source joint indices (None: every effector);
    each must be a joint of MOTION and one of its effectors, else one line."""
    from ..core.contacts import effector_points, limb_chains
    from ..errors import InputError
    from ..io.load import split_spec
    if args.contact_joints is None:
        return None
    where = split_spec(args.motion)[0]
    only = contact_joints(args.contact_joints, src.skeleton, where)
    pts = set(effector_points(limb_chains(src.skeleton, src)[0]).tolist())
    bad = [src.skeleton.names[j] for j in only if j not in pts]
    if bad:
        raise InputError(where, f"--contact-joints: {bad[0]!r} is not a foot, toe, paw or hand of the "
                                f"skeleton (its effectors: "
                                f"{', '.join(src.skeleton.names[j] for j in sorted(pts)) or 'none'})")
    return only


def _write_gltf_or_fbx(out, tpath, target_is_fbx, motion, joint_nodes, name, morph_slots=None) -> str:
    """Write OUT.glb/.gltf/.fbx = the target plus the clip; returns the clip's name.
    An FBX target is extended through its cached GLB (whose nodes the asset's
    ``joint_nodes`` index); an FBX output is that GLB written by Blender."""
    from ..io.gltf_append import append_animation
    if target_is_fbx:
        from ..io.fbx import fbx_to_glb
        tpath = fbx_to_glb(tpath)
    if out.suffix.lower() != ".fbx":
        return append_animation(tpath, out, motion, joint_nodes, name, morph_slots=morph_slots)
    import tempfile

    from ..io.fbx import write_fbx
    with tempfile.TemporaryDirectory(prefix="morphplayer-retarget-") as d:
        glb = Path(d) / "out.glb"
        name = append_animation(tpath, glb, motion, joint_nodes, name, morph_slots=morph_slots)
        write_fbx(out, glb, motion.fps)
    return name


def run(args) -> int:
    from ..errors import InputError, check_output_path, refuse_overwriting
    from ..io.load import FBX_SUFFIXES, is_gltf, load_placed, split_spec
    from ..io.mapfile import read_mapfile
    from ..io.retarget_run import morph_pair, retarget_loaded, target_limits_for, target_slots

    out = Path(args.output)
    kind = out.suffix.lower()
    if kind not in (".bvh", ".glb", ".gltf", ".fbx"):
        raise InputError(out, f"output must be .bvh, .glb, .gltf or .fbx, not {kind or '(no suffix)'}")
    tpath, _ = split_spec(args.onto)
    check_output_path(out)
    # Never overwrite what is being read: the source motion, the map, or a BVH
    # target (a .glb target may be extended in place: its clips are kept).
    refuse_overwriting(out, [split_spec(args.motion)[0], args.map], "input")
    target_is_fbx = tpath.suffix.lower() in FBX_SUFFIXES
    if kind == ".bvh" or target_is_fbx:  # an FBX is rewritten by Blender, not extended in place
        refuse_overwriting(out, [tpath], "target")
    if kind != ".bvh" and not (is_gltf(tpath) or target_is_fbx):
        raise InputError(tpath, f"OUT{kind} adds the clip to the target's glTF, but the target is not glTF "
                                "(write OUT.bvh, or retarget --onto a .glb)")
    if kind == ".fbx":
        from ..io.fbx import check_blender
        check_blender(out)  # before the work: without Blender nothing could be written

    units = per_input(args.units, 2, "--units")
    ups = per_input(args.up, 2, "--up")
    aligns = check_align(per_input(args.align_pose, 2, "--align-pose"))
    # InputError naming the file for any bad motion (and a bad #Animation)
    src, src_asset, src_place = load_placed(args.motion, units[0], ups[0])
    tgt, asset, tgt_place = load_placed(args.onto, units[1], ups[1])
    # Said once the output is written: bad input gets one line, nothing else.
    notes = [n for n in (placement_note("MOTION", args.motion, src_place),
                         placement_note("TARGET", args.onto, tgt_place)) if n]
    mapping = read_mapfile(args.map)
    limits = None if args.no_limits else target_limits_for(args.map, tgt, asset, tgt_place, args.limits)
    t0 = time.perf_counter()
    only = None if args.no_contacts else _contact_only(args, src)
    done = retarget_loaded(src, tgt, tgt_place, mapping, aligns, (args.motion, args.onto),
                           say=lambda msg: _progress(args, msg), map_name=args.map, limits=limits,
                           contacts=not args.no_contacts, contact_only=only,
                           morph=morph_pair(src_asset, asset))
    motion, r, F, report = done.motion, done.retargeter, src.num_frames, done.limits_report
    notes += done.notes
    tgt_skel = motion.skeleton
    dt = time.perf_counter() - t0
    if F > CHUNK:
        _progress(args, f"writing {out}")
    if kind == ".bvh":
        from ..io.bvh import write_bvh
        write_bvh(out, motion)
        what = f"{F} frames"
    else:
        name = _write_gltf_or_fbx(out, tpath, target_is_fbx, motion, asset.joint_nodes,
                                  args.name or src.name or "retargeted", target_slots(asset))
        what = f"animation {name!r}, {F} frames"
    # A glTF's own animations come first, so name the new one for viewing.
    play = f"; play it: morphplayer view {out}" + (f"#{name}" if kind != ".bvh" else "")
    _progress(args, f"wrote {out}: {what} on {tgt_skel.num_joints} joints "
                    f"(hip-height scale {r.scale:.4g}, retargeted in {dt * 1e3:.0f} ms){notes_clause(notes)}{play}")
    if report is not None and report.hits:
        _progress(args, f"limits: {len(report.hits)} joints went past their range (--no-limits: none applied)")
        for line in report.lines():
            _progress(args, f"  {line}")
    return 0
