"""The surface morph's remaining triangle flips, one by one, and what kind
each is (:mod:`morphplayer.core.surface_flips`).

    .venv/bin/python benchmarks/diag_surface_flips.py [--samples 39] [--add-worst-pose] [--list] [--json OUT]

For the built-in dog -> man and (with the test data) Fox -> CesiumMan: the
flips ``tests/core/test_surface_flips.py`` counts at ``--samples`` times
strictly inside the window, each classified by

- where: ``end`` (the partner end itself is inverted at that pose: the
  triangle laid on the other surface folds there) or ``middle``;
- the untangling's poses at the same ``w``: ``unseen`` (the triangle's
  smallest turn there is above 0.5: a pose the untangling never met),
  ``edge`` (0 to 0.5), ``left`` (below 0: turned over there too);
- joints: ``same`` / ``other`` / ``one-sided`` meta joints of the corners'
  own and partner influences.

``--add-worst-pose``: the worst time's pose (largest visible share) is
added to the untangling's poses and the meta-mesh rebuilt: how many of that
time's flips are left says whether testing more poses can undo them.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.common import DATA, machine, write_json  # noqa: E402


def sessions():
    """``(name, Session)``: dog -> man and, with the test data, Fox -> CesiumMan."""
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    yield "dog -> man", load_session(assets_dir() / "demo.scene.json")
    fox, man = DATA / "gltf" / "Fox.glb", DATA / "gltf" / "CesiumMan.glb"
    if fox.exists() and man.exists():
        from morphplayer.io.mapfile import read_mapfile
        from morphplayer.player.scene import load_character
        from morphplayer.player.session import Session
        yield "Fox -> CesiumMan", Session(load_character(f"{fox}#Walk", units="cm"),
                                          load_character(str(man), key="b"),
                                          read_mapfile(ROOT / "tests" / "data" / "map_fox_cesiumman.json"))


def _build(s):
    from morphplayer.core.surface_morph import surface_morph
    return surface_morph(s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters],
                         use_cache=False)


def _frames(s, samples):
    """``(frames [(w, skin_a, skin_b)], phases [(w, phase_a, phase_b)])`` at
    ``samples`` times strictly inside the window."""
    start, end = s.window
    frames, phases = [], []
    durations = [float(m.duration) for m in s.rig.motions]
    for u in np.linspace(0.0, 1.0, samples + 2)[1:-1]:
        t = start + u * (end - start)
        f = s.evaluate(t)
        ta, tb, _ = s.plan.times(t)
        frames.append((f.w, f.characters[0].skin, f.characters[1].skin))
        phases.append((f.w, ta / durations[0], tb / durations[1]))
    return frames, phases


def _shares(mm, records, frames):
    """Visible share per frame (A's flips weighted ``1 - w``, B's ``w``)."""
    counts = [int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == s)) for s in (0, 1)]
    share = np.zeros(len(frames))
    for r in records:
        share[r.frame] += (1.0 - r.w if r.side == 0 else r.w) / counts[r.side]
    return share


def _kind(r):
    where = "end" if r.end else "middle"
    seen = "unseen" if r.at_poses > 0.5 else ("edge" if r.at_poses >= 0.0 else "left")
    return where, seen, r.joints


def diagnose(name, s, samples, add_worst, listing):
    from morphplayer.core import surface_morph as sm_mod
    from morphplayer.core.surface_flips import classify_flips, morph_flip_records
    sm = _build(s)
    mm = sm.mesh
    frames, phases = _frames(s, samples)
    records = morph_flip_records(mm, frames)
    paired = np.asarray([k == "pair" for k in s.rig.meta.kind])
    to_meta = sm_mod.mesh_meta_joints(s.rig.meta, [c.skin_binding() for c in s.characters])
    records = classify_flips(mm, records, sm_mod.untangle_skins(s.rig, sm_mod.UNTANGLE_POSES), to_meta, paired)
    share = _shares(mm, records, frames)
    kinds = Counter(_kind(r) for r in records)
    triangles = {(r.side, r.triangle) for r in records}
    out = {"pair": name, "flips": len(records), "triangles": len(triangles),
           "worst_share": float(share.max()), "mean_share": float(share.mean()),
           "kinds": {" / ".join(k): v for k, v in sorted(kinds.items())}}
    print(f"{name}: {len(records)} flips (frame x triangle), {len(triangles)} triangles; visible share "
          f"worst {100 * share.max():.4f}% mean {100 * share.mean():.4f}%")
    for k, v in sorted(kinds.items(), key=lambda kv: -kv[1]):
        print(f"    {' / '.join(k):32s} {v:4d}")
    if listing:
        for r in records:
            print(f"    frame {r.frame:2d} w {r.w:.3f} side {r.side} tri {r.triangle:5d} t {r.t:.3f} "
                  f"end {int(r.end)} at_poses {r.at_poses:+.3f} {r.joints}")
    if add_worst and len(records):
        k = int(np.argmax(share))
        pose = phases[k]
        before = [r for r in records if r.frame == k]
        saved = sm_mod.UNTANGLE_POSES
        sm_mod.UNTANGLE_POSES = tuple(saved) + (tuple(float(x) for x in pose),)
        try:
            mm2 = _build(s).mesh
        finally:
            sm_mod.UNTANGLE_POSES = saved
        after = morph_flip_records(mm2, [frames[k]])
        kept = {(r.side, r.triangle) for r in before} & {(r.side, r.triangle) for r in after}
        out["worst_pose"] = {"w_phase_a_phase_b": [float(x) for x in pose], "before": len(before),
                             "after": len(after), "same_triangles_left": len(kept)}
        print(f"    worst time's pose (w {pose[0]:.3f}, phases {pose[1]:.4f} / {pose[2]:.4f}) added to the "
              f"untangling: {len(before)} flips there -> {len(after)} ({len(kept)} of the same triangles)")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=39)
    ap.add_argument("--add-worst-pose", action="store_true")
    ap.add_argument("--list", action="store_true", help="one line per flip")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("MORPHPLAYER_CACHE_DIR", tempfile.mkdtemp(prefix="diag_flips_"))
    print(machine())
    res = [diagnose(name, s, args.samples, args.add_worst_pose, args.list) for name, s in sessions()]
    if args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
