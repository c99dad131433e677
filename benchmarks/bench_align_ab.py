"""The alignment before / after, in one process (issue 11, speed): equality of
every field over bench_composite.py's pairs, and first-sight timings alternated.

    .venv/bin/python benchmarks/bench_align_ab.py --base DIR [--n 30]

``DIR``: a checkout of the code before (``git archive REV | tar -x -C DIR``);
its ``morphplayer`` is copied under another name so both load side by side.
1. Equality: for CMU 02_01 onto every corpus biped and back onto 01_01, the
   dog onto Fox and every corpus quadruped and back (``map suggest``'s maps,
   suggested once by this tree and bound by each), both fits: every array
   field of the two ``Alignment`` s compared bit for bit (else the largest
   difference), methods and references equal.
2. Timing: 01_01 onto 12_01 (identity map) and onto Fox (``map_cmu_fox.json``)
   on first sight (fresh skeletons: a new Skeleton misses every per-skeleton
   cache), with the skeletons' own rest FK and IK rig computed beforehand
   (``align``'s own work: its rest tables and the per-joint loop) and without
   (what ``align`` costs as the first caller of those); CPU time of the
   thread, best / median of N alternated, and before/after ratios.
"""
from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from common import DATA, ROOT, alternated

FIELDS = ("src_rest_rot", "src_rest_pos", "tgt_rest_rot", "tgt_rest_pos", "residual_deg", "bone_axis")


def equality(pkgs) -> str:
    from bench_composite import real_pairs, suggested
    from morphplayer.io.load import load_motion

    def load(p):
        try:
            return load_motion(p)
        except Exception:  # a file this tree cannot read is left out, as bench_composite does
            return None
    jobs = real_pairs(load)
    n = same = 0
    worst = (0.0, None)
    for label, s, t in jobs:
        pairs = suggested(s, t.skeleton, t)
        if not pairs:
            continue
        als = []
        for pkg in pkgs:
            co, al = (importlib.import_module(f"{pkg}.core.{x}") for x in ("correspondence", "alignment"))
            b = co.bind_mapping(co.Mapping(pairs), s.skeleton, t.skeleton)
            als.append([al.align(b, chain_fit=c) for c in (True, False)])
        for a, b in zip(*als):
            n += 1
            assert a.method == b.method and a.refs == b.refs, label
            fa = [getattr(a, f) for f in FIELDS] + [a.target.rest_rot]
            fb = [getattr(b, f) for f in FIELDS] + [b.target.rest_rot]
            if all(np.array_equal(x, y) for x, y in zip(fa, fb)):
                same += 1
            else:
                d = max(float(np.abs(x - y).max()) for x, y in zip(fa, fb))
                worst = max(worst, (d, label), key=lambda w: w[0])
    return (f"{n} alignments ({n // 2} pairs x both fits): {same} bit-identical in every field"
            + (f"; largest difference {worst[0]:.3g} ({worst[1]})" if same < n else ""))


def setup(pkg, tgt, warm):
    m = lambda n: importlib.import_module(f"{pkg}.{n}")  # noqa: E731
    co, al, ik = m("core.correspondence"), m("core.alignment"), m("core.ik_rig")
    src = m("io.bvh").read_bvh(DATA / "bvh" / "01_01.bvh").skeleton
    if tgt == "12_01":
        t = m("io.bvh").read_bvh(DATA / "bvh" / "cmu_12_01_walk.bvh").skeleton
        mp = co.identity_mapping(src, t)
    else:
        t = m("io.gltf").read_gltf(DATA / "gltf" / "Fox.glb").skeleton
        mp = m("io.mapfile").read_mapfile(ROOT / "tests" / "data" / "map_cmu_fox.json")

    def prep():
        b = co.bind_mapping(mp, src.with_rest_rot(src.rest_rot), t.with_rest_rot(t.rest_rot))
        if warm:
            for sk in (b.source, b.target):
                sk.rest_world(), sk.rest_extent(), ik.find_ik_rig(sk)
        return b
    return prep, al.align


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="a checkout of the code before")
    ap.add_argument("--n", type=int, default=30)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    tmp = Path(tempfile.mkdtemp(prefix="morph_align_ab_"))
    try:
        shutil.copytree(args.base / "morphplayer", tmp / "morphbase", ignore=shutil.ignore_patterns("__pycache__"))
        sys.path.insert(0, str(tmp))
        sys.path.insert(0, str(ROOT))
        print(f"after = {ROOT}, before = {args.base}; load {os.getloadavg()[0]:.2f}")
        print(equality(("morphbase", "morphplayer")), flush=True)
        for warm in (True, False):
            for tgt in ("12_01", "Fox"):
                (pa, fa), (pb, fb) = setup("morphbase", tgt, warm), setup("morphplayer", tgt, warm)
                ta, tb = alternated((pa, fa), (pb, fb), args.n)
                print(f"{'rest FK + IK rig warm' if warm else 'fresh skeletons      '} {tgt:5s} before best "
                      f"{ta.min():6.2f} med {np.median(ta):6.2f} ms | after best {tb.min():6.2f} med "
                      f"{np.median(tb):6.2f} | before/after: best {ta.min() / tb.min():.2f}x, median "
                      f"{np.median(ta) / np.median(tb):.2f}x, per round {np.median(ta / tb):.2f}x | load "
                      f"{os.getloadavg()[0]:.2f}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
