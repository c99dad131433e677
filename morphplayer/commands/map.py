"""``morphplayer map suggest SOURCE TARGET -o MAP.json [--json]``.

Suggests a bone correspondence between two skeletons (names, topology,
symmetry, rest geometry: :mod:`morphplayer.core.suggest`) and writes it as the
mapping file of DESIGN.md, atomically, with a ``confidence`` list parallel to
``pairs``.  Prints the pairs (``--json``: with confidences and reasons, for
scripts).  Bad input: one line on stderr, exit 2, no output file.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("map", help="make joint mapping files (map suggest)",
                       description="Tools for joint mapping files (DESIGN.md).")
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
    s.set_defaults(func=run_suggest)


def run_suggest(args) -> int:
    from ..core.suggest import suggest_mapping, suggestion_json
    from ..errors import InputError, atomic_write
    from ..io.load import load_motion

    out = Path(args.output)
    if out.suffix.lower() != ".json":
        raise InputError(out, f"the mapping file must be .json, not {out.suffix or '(no suffix)'}")
    if not 0.0 <= args.min_confidence <= 1.0:
        raise InputError("--min-confidence", f"{args.min_confidence:g} is outside 0..1")
    src = load_motion(args.source).skeleton
    tgt = load_motion(args.target).skeleton
    pairs = suggest_mapping(src, tgt, min_confidence=args.min_confidence)
    if not pairs:
        raise InputError(args.target, f"no joint of {args.source} found a partner here; nothing to write")
    doc = suggestion_json(pairs, args.source, args.target)
    # One pair a line: these files are read and corrected by hand.
    text = ("{\n" f' "source": {json.dumps(doc["source"])},\n "target": {json.dumps(doc["target"])},\n'
            ' "pairs": [\n' + ",\n".join(f"  {json.dumps(p)}" for p in doc["pairs"]) + "\n ],\n"
            f' "confidence": {json.dumps(doc["confidence"])}\n' "}")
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
      f"{tgt.num_joints - len(used_t)} of {tgt.num_joints} target joints; wrote {out}\n")
    return 0
