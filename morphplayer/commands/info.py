"""``morphplayer info FILE [--json]``: what a skeleton/motion file holds."""
from __future__ import annotations

import json
import sys

import numpy as np


def register(sub):
    p = sub.add_parser("info", help="show joints, frames, fps, duration, size and animations of a file",
                       description="Show the skeleton (as a tree), frames, fps, duration, height and, for glTF, "
                                   "the animations and mesh of a BVH / glTF / GLB file.")
    p.add_argument("file", help="a .bvh, .glb, .gltf, .vrm or .vrma file (FILE.glb#Anim picks an animation)")
    p.add_argument("--json", action="store_true",
                   help='print {"joints", "parents", "frames", "fps", "animations", ...} for scripts')
    p.set_defaults(func=run)


def describe(spec) -> dict:
    """The facts ``info`` prints, as a dict (also the ``--json`` output)."""
    return _describe(spec)[0]


def _describe(spec):
    """``(facts, skeleton)``: one read of the file for both."""
    from ..io.load import load_motion_and_asset
    from ..core.fk import motion_fk, end_site_positions

    animations, mesh = [], None
    m, asset = load_motion_and_asset(spec)   # one read: its warnings print once
    if asset is not None:
        animations = list(asset.animations)
        if asset.mesh is not None:
            mesh = {"vertices": int(asset.mesh.num_vertices), "triangles": int(len(asset.mesh.triangles))}
            mt = asset.mesh.morph
            if mt is not None:   # morph targets: names, default weights, the clip's weight range
                mesh["morph_targets"] = [{"name": n, "default": round(float(d), 6)} for n, d in zip(mt.names, mt.default)]
                if m.morph_weights is not None and m.morph_weights.shape[1] == mt.count:
                    for e, lo, hi in zip(mesh["morph_targets"], m.morph_weights.min(0), m.morph_weights.max(0)):
                        e["animated"] = [round(float(lo), 6), round(float(hi), 6)]
    skel = m.skeleton
    wr, wp = motion_fk(m)
    pts = np.concatenate([wp, end_site_positions(skel, wr, wp)], axis=1)
    ext = (pts.max(axis=(0, 1)) - pts.min(axis=(0, 1)))
    out = {
        "file": str(spec),
        "joints": list(skel.names),
        "parents": [int(p) for p in skel.parents],
        "end_sites": int(len(skel.end_parents)),
        "frames": int(m.num_frames),
        "fps": round(float(m.fps), 6),
        "duration": round(float(m.duration), 6),
        "height": round(float(skel.height()), 6),
        "size": round(float(skel.size()), 6),
        "extent": [round(float(x), 6) for x in ext],
        "unit": skel.unit or "file units",
        "animations": animations,
    }
    # What the other commands' ``--units auto --up auto`` make of the file.
    from ..core.units import resolve
    from ..io.load import declared_convention
    pl = resolve(m, "auto", "auto", *declared_convention(spec))
    out["detected"] = {"units": pl.unit, "scale_to_m": pl.scale, "up": pl.up, "kind": pl.kind or "other",
                       "size_m": round(pl.size_m, 6), "why": pl.note}
    # How map suggest reads the body (core/body_labels.py): what pairs will follow.
    from ..core.body_labels import label_body
    bl = label_body(skel, m)
    st = bl.structure
    out["body"] = {"kind": st.kind, "up": _axis(st.up), "forward": _axis(st.forward),
                   "legs": sum(lm.cls == "leg" for lm in st.limbs), "arms": sum(lm.cls == "arm" for lm in st.limbs),
                   "ik_effectors": [skel.names[j] for j in bl.effectors], "labels": bl.as_dict()}
    if mesh:
        out["mesh"] = mesh
    return out, skel


def _axis(v) -> str:
    """``+Y``-style name of a unit vector on an axis, else its rounded components."""
    k = int(np.argmax(np.abs(v)))
    if abs(abs(float(v[k])) - 1.0) < 1e-6:
        return ("+" if v[k] > 0 else "-") + "XYZ"[k]
    return "(" + ", ".join(f"{float(x):.2f}" for x in v) + ")"


def run(args) -> int:
    d, skel = _describe(args.file)
    if args.json:
        json.dump(d, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    from ..core.motion import nominal_rate
    from ..io.load import split_spec
    w = sys.stdout.write
    w(f"{d['file']}\n")
    w(f"  joints     {len(d['joints'])} (+{d['end_sites']} end sites)\n")
    if d["animations"]:
        # A glTF keeps key times, not frames: say which clip and that it was
        # resampled, rather than print a fitted rate such as 29.6471 fps.
        name = split_spec(args.file)[1] or d["animations"][0]
        w(f"  frames     {d['frames']} over {d['duration']:.3f} s ({name!r}, resampled at about "
          f"{nominal_rate(d['fps']):g} fps)\n")
    else:
        w(f"  frames     {d['frames']} at {d['fps']:g} fps = {d['duration']:.3f} s\n")
    w(f"  rest pose  height {d['height']:.4g} {d['unit']} (along the file's Y)\n")
    w(f"  motion     extent {' x '.join(f'{x:.4g}' for x in d['extent'])} (x y z, all frames)\n")
    det = d["detected"]
    kind = det["kind"] if det["kind"] in ("biped", "quadruped") else "figure"
    w(f"  detected   {det['units']}, {det['up']} up: a {kind} {det['size_m']:.3g} m "
      f"(--units/--up auto; {det['why']})\n")
    b = d["body"]
    body = {"biped": "a biped", "quadruped": "a quadruped", "legless": "a legless body"}.get(b["kind"], "a figure")
    ik = f"; IK effectors {', '.join(b['ik_effectors'])}" if b["ik_effectors"] else ""
    w(f"  body       {body}, up {b['up']}, facing {b['forward']}: {b['legs']} legs, {b['arms']} arms{ik} "
      f"(how map suggest reads it; labels in the tree)\n")
    if d["animations"]:
        w(f"  animations {', '.join(d['animations'])}\n")
    if "mesh" in d:
        w(f"  mesh       {d['mesh']['vertices']} vertices, {d['mesh']['triangles']} triangles\n")
        targets = d["mesh"].get("morph_targets", [])
        for e in targets[:8]:   # a face rig has dozens: the first ones, then the count
            anim = f", animated {e['animated'][0]:.3g}..{e['animated'][1]:.3g}" if "animated" in e else ""
            w(f"  morph      {e['name']}: weight {e['default']:.3g}{anim}\n")
        if len(targets) > 8:
            w(f"  morph      ... {len(targets) - 8} more targets (--json lists all)\n")
    w("  skeleton\n")
    labels = b["labels"]
    for line in skel.summary_tree().splitlines():
        lab = labels.get(line.strip())
        w(f"    {line}  [{lab}]\n" if lab and lab != "extra" else f"    {line}\n")
    return 0
