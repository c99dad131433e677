"""Before/after of the retarget + contacts rows of ``bench_retarget.py``, in
one process: two checkouts' ``morphplayer`` side by side, their calls
alternated (the order flipped every round), so both see the same load.

    .venv/bin/python benchmarks/bench_retarget_ab.py --base DIR [--rows first,cold,newmap,cached,plant]
        [--targets 12_01,Fox] [--n 40] [--wall]

``DIR``: a checkout of the code before (``git archive REV | tar -x -C DIR``);
its ``morphplayer`` package is copied under another name into a temporary
folder (the package imports itself relatively, so both load at once).  Rows
as in ``bench_retarget.py`` (first sight, cold, new map, cached: retarget +
contacts on 01_01's 2752 frames) plus ``plant`` (the contacts step alone on a
retargeted clip).  CPU time of the thread (``--wall``: wall-clock time, the
one to read where a kernel runs on several cores), compiled kernels warm; printed:
best and median of each side and the after/before ratios (of the bests, of
the medians, and the median of the round-by-round ratios).  On a machine
shared with other work, wall and CPU times of one version move by 2x between
runs; ratios taken within one run like this move by a few percent.
"""
from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", ROOT.parent / "shared" / "data"))


def setup(pkg: str, row: str, tgt: str, n: int):
    """The row's call on package ``pkg`` (``morphplayer`` or the copy of the base)."""
    m = lambda name: importlib.import_module(f"{pkg}.{name}")  # noqa: E731
    pk, ct, co, rt, fp = (m(f"core.{x}") for x in ("plant_kernels", "contacts", "correspondence", "retarget",
                                                     "foot_plant"))
    Motion, read_bvh = m("core.motion").Motion, m("io.bvh").read_bvh
    src = read_bvh(DATA / "bvh" / "01_01.bvh")
    if tgt == "12_01":
        tskel = read_bvh(DATA / "bvh" / "cmu_12_01_walk.bvh").skeleton
        mapping = co.identity_mapping(src.skeleton, tskel)
    else:
        tskel = m("io.gltf").read_gltf(DATA / "gltf" / "Fox.glb").skeleton
        mapping = m("io.mapfile").read_mapfile(ROOT / "tests" / "data" / "map_cmu_fox.json")
    pk.warm_up(block=True)
    b = co.bind_mapping(mapping, src.skeleton, tskel)

    def run(bound, s=src):
        r = rt.build_retargeter(bound, s)
        return fp.plant_contacts(r.retarget(), s, bound, hips=(r.h_source, r.h_target), floor=r.ground)
    fresh = lambda sk: sk.with_rest_rot(sk.rest_rot)  # noqa: E731 - same data, every per-skeleton cache misses
    pairs = iter([(Motion(fresh(src.skeleton), src.fps, src.local_rot, src.root_pos, src.local_pos, src.name),
                   fresh(tskel)) for _ in range(n + 3)])
    r0 = rt.build_retargeter(b, src)
    out0 = r0.retarget()

    def first():
        s, t = next(pairs)
        return run(co.bind_mapping(mapping, s.skeleton, t), s)

    def cold():
        ct._CHAINS.clear()
        return run(co.bind_mapping(mapping, src.skeleton, tskel))
    rows = dict(first=first, cold=cold, newmap=lambda: run(co.bind_mapping(mapping, src.skeleton, tskel)),
                cached=lambda: run(b),
                plant=lambda: fp.plant_contacts(out0, src, b, hips=(r0.h_source, r0.h_target), floor=r0.ground))
    return rows[row]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="a checkout of the code before")
    ap.add_argument("--rows", default="first,cold,newmap,cached")
    ap.add_argument("--targets", default="12_01,Fox")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--wall", action="store_true", help="wall-clock time (parallel kernels), not the thread's CPU")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="morph_ab_"))
    try:
        shutil.copytree(args.base / "morphplayer", tmp / "morphbase",
                        ignore=shutil.ignore_patterns("__pycache__"))
        sys.path.insert(0, str(tmp))
        sys.path.insert(0, str(ROOT))
        load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
        clock = time.perf_counter if args.wall else time.thread_time
        print(f"after = {ROOT}, before = {args.base}; best of {args.n} alternated; "
              f"{'wall' if args.wall else 'thread CPU'} time; load {load[0]:.1f}")
        for row in args.rows.split(","):
            for tgt in args.targets.split(","):
                fa, fb = setup("morphbase", row, tgt, args.n), setup("morphplayer", row, tgt, args.n)
                fa(), fb(), fa(), fb()
                ta, tb = [], []
                for it in range(args.n):
                    for f, ts in (((fa, ta), (fb, tb)) if it % 2 else ((fb, tb), (fa, ta))):
                        t0 = clock()
                        f()
                        ts.append(clock() - t0)
                ta, tb = np.array(ta) * 1e3, np.array(tb) * 1e3
                print(f"{row:7s} {tgt:5s} before best {ta.min():7.2f} ms med {np.median(ta):7.2f} | "
                      f"after best {tb.min():7.2f} med {np.median(tb):7.2f} | after/before: best "
                      f"{tb.min() / ta.min():.3f}, median {np.median(tb) / np.median(ta):.3f}, "
                      f"per round {np.median(tb / ta):.3f}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
