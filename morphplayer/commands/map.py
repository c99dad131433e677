"""``morphplayer map suggest SOURCE TARGET -o MAP.json [--json]``.

Suggests a bone correspondence between two skeletons (names, topology,
symmetry, rest geometry: :mod:`morphplayer.core.suggest`) and writes it as the
mapping file of DESIGN.md, atomically, with a ``confidence`` list parallel to
``pairs``.  Prints the pairs (``--json``: with confidences and reasons, for
scripts).  Bad input: one line on stderr, exit 2, no output file.

``--units``/``--up`` (:mod:`.character_options`): the skeletons are compared
in Y up, metres.  ``--align-pose``: suggest from those poses (a degenerate
rest pose misleads the geometry) and record them in the map's
``align_pose``, so ``retarget`` and ``transition`` align on them too.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .character_options import add_options, check_align, notes_clause, per_input, placement_note


def register(sub):
    p = sub.add_parser("map", help="make joint mapping files (map suggest)",
                       description="Tools for joint mapping files: JSON objects {\"pairs\": [[source joint, target joint], "
                                   "...]} that retarget, transition and scenes read.")
    msub = p.add_subparsers(dest="map_command", metavar="ACTION")
    msub.required = True
    s = msub.add_parser(
        "suggest", help="suggest a joint correspondence between two skeletons",
        description="Suggest pairs [source joint, target joint] from names, topology, symmetry and rest "
                    "geometry; works across naming conventions and species (a man's arms onto a dog's "
                    "front legs).  Joints without a good partner stay unmapped.  Writes MAP.json.")
    s.add_argument("source", metavar="SOURCE", help="source skeleton: FILE.bvh or FILE.glb[#Animation]")
    s.add_argument("target", metavar="TARGET", help="target skeleton: FILE.bvh or FILE.glb[#Animation]")
    s.add_argument("-o", "--output", required=True, metavar="MAP.json", help="mapping file to write")
    s.add_argument("--json", action="store_true",
                   help='print {"source", "target", "pairs": [{"source", "target", "confidence", "reason"}], '
                        '"unmapped_source", "unmapped_target"} on stdout')
    s.add_argument("--min-confidence", type=float, default=0.3, metavar="C",
                   help="leave out pairs below this confidence (0..1, default 0.3)")
    s.add_argument("--for-morph", action="store_true",
                   help="a map the morph (transition, view) accepts too: pairs nest the same way in both "
                        "skeletons, so a game rig's IK feet stay unpaired (retargeting places them anyway)")
    add_options(s, "SOURCE,TARGET")
    s.set_defaults(func=run_suggest)


def run_suggest(args) -> int:
    from ..core.suggest import suggest_mapping, suggestion_json
    from ..errors import InputError, atomic_write, check_output_path, refuse_overwriting
    from ..core.pose_choice import choose_align_pose
    from ..io.load import load_placed, split_spec

    out = Path(args.output)
    if out.suffix.lower() != ".json":
        raise InputError(out, f"the mapping file must be .json, not {out.suffix or '(no suffix)'}")
    check_output_path(out)
    refuse_overwriting(out, [split_spec(args.source)[0], split_spec(args.target)[0]], "input")
    if not 0.0 <= args.min_confidence <= 1.0:
        raise InputError("--min-confidence", f"{args.min_confidence:g} is outside 0..1")
    units = per_input(args.units, 2, "--units")
    ups = per_input(args.up, 2, "--up")
    aligns = check_align(per_input(args.align_pose, 2, "--align-pose"))
    motions, notes, align_doc = [], [], {}
    for spec, u, up, ap, role in ((args.source, units[0], ups[0], aligns[0], "source"),
                                  (args.target, units[1], ups[1], aligns[1], "target")):
        m, _, place = load_placed(spec, u, up)
        n = placement_note(role.upper(), spec, place)
        notes += [n] if n else []
        if ap is not None:
            try:
                m, frame, why = choose_align_pose(m, ap)
            except ValueError as e:
                raise InputError(split_spec(spec)[0], f"--align-pose: {e}") from None
            align_doc[role] = ap
            if frame is not None:
                notes.append(f"{role} aligns on {why}")
        motions.append(m)
    ms, mt = motions
    src, tgt = ms.skeleton, mt.skeleton
    # The motions vote for each figure's facing (the way it walks).
    pairs = suggest_mapping(src, tgt, min_confidence=args.min_confidence, source_motion=ms, target_motion=mt,
                            for_morph=args.for_morph)
    if not pairs:
        raise InputError(args.target, f"no joint of {args.source} found a partner here; nothing to write")
    doc = suggestion_json(pairs, args.source, args.target)
    if align_doc:
        doc["align_pose"] = align_doc
    # One pair a line: these files are read and corrected by hand.
    text = ("{\n" f' "source": {json.dumps(doc["source"])},\n "target": {json.dumps(doc["target"])},\n'
            ' "pairs": [\n' + ",\n".join(f"  {json.dumps(p)}" for p in doc["pairs"]) + "\n ],\n"
            + (f' "align_pose": {json.dumps(align_doc)},\n' if align_doc else "")
            + f' "confidence": {json.dumps(doc["confidence"])}\n' "}")
    assert json.loads(text) == doc
    try:
        with atomic_write(out, "w") as f:
            f.write(text + "\n")
    except OSError as e:
        raise InputError(out, f"cannot write: {e.strerror or e}") from None

    used_s = {p.source for p in pairs}
    used_t = {p.target for p in pairs}
    if args.json:
        json.dump({"source": str(args.source), "target": str(args.target), "output": str(out),
                   "pairs": [{"source": p.source, "target": p.target, "confidence": p.confidence,
                              "reason": p.reason} for p in pairs],
                   "unmapped_source": [n for n in src.names if n not in used_s],
                   "unmapped_target": [n for n in tgt.names if n not in used_t]},
                  sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    w = sys.stdout.write
    ws = max(len(p.source) for p in pairs)
    wt = max(len(p.target) for p in pairs)
    for p in pairs:
        w(f"{p.source:<{ws}}  ->  {p.target:<{wt}}  {p.confidence:.2f}  {p.reason}\n")
    w(f"{len(pairs)} pairs; unmapped: {src.num_joints - len(used_s)} of {src.num_joints} source joints, "
      f"{tgt.num_joints - len(used_t)} of {tgt.num_joints} target joints; wrote {out}{notes_clause(notes)}\n")
    return 0
