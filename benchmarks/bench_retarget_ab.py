"""Before/after of the retarget + contacts rows of ``bench_retarget.py``, in
one process: two checkouts' ``morphplayer`` side by side, their calls
alternated (the order flipped every round), so both see the same load.

    .venv/bin/python benchmarks/bench_retarget_ab.py --base DIR [--rows first,cold,newmap,cached,plant]
        [--targets 12_01,Fox] [--n 40] [--wall] [--equality]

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

``--equality`` first compares the two checkouts' outputs bit for bit: the
retarget (all frames) and the contacts step (planted clip, weights, drop,
contacts) of 01_01 onto 12_01 and Fox, 12_01 onto 01_01 and Fox, and
``bench_composite.py``'s real pairs (CMU 02_01 onto every corpus biped and
back onto 01_01, the built-in dog onto Fox and every corpus quadruped and
back; ``map suggest``'s maps, suggested once by this tree), compiled kernels
warm, then again with them off (``MORPHPLAYER_KERNELS=0``).  With
``--tolerance TOL`` they count as the same when every discrete output
(contacts) is equal and every float one within ``TOL`` (lengths: root and
local positions, planted ones, the drop, and every joint's world position of
the retarget and of the planted clip, relative to the target figure's
height; weights as they are; the rotations are judged by those positions,
their largest difference printed beside), and the worst difference is
printed.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import DATA, ROOT, alternated  # noqa: E402  (this script's folder is on sys.path)


def _timed(f):
    """``f()`` as :func:`common.alternated`'s ``(prepare, run)``: nothing to prepare."""
    return (lambda: None), (lambda _: f())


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


def outputs(pkg: str, src, tgt_motion, pairs):
    """Every array of package ``pkg``'s retarget + contacts of ``src`` onto
    ``tgt_motion``'s skeleton through ``pairs`` (or the identity map)."""
    m = lambda name: importlib.import_module(f"{pkg}.{name}")  # noqa: E731
    co, rt, fp = m("core.correspondence"), m("core.retarget"), m("core.foot_plant")
    Motion = m("core.motion").Motion
    Skeleton = m("core.skeleton").Skeleton
    same = lambda cls, x: cls(**{f.name: getattr(x, f.name) for f in dataclasses.fields(cls) if f.init})  # noqa: E731
    s = same(Motion, src)  # the package's own Motion and Skeleton types, the same data
    object.__setattr__(s, "skeleton", same(Skeleton, src.skeleton))
    s = same(Motion, s)
    t = same(Skeleton, tgt_motion.skeleton)
    if pairs is None:
        mp = co.identity_mapping(s.skeleton, t)
    elif isinstance(pairs, Path):
        mp = m("io.mapfile").read_mapfile(pairs)
    else:
        mp = co.Mapping(pairs)
    b = co.bind_mapping(mp, s.skeleton, t)
    r = rt.build_retargeter(b, s)
    out = r.retarget()
    p = fp.plant_contacts(out, s, b, hips=(r.h_source, r.h_target), floor=r.ground)
    motion_fk = m("core.fk").motion_fk
    return [out.local_rot, out.root_pos, out.local_pos, p.motion.local_rot, p.motion.root_pos, p.motion.local_pos,
            p.weights, p.drop, p.source_contacts, p.target_contacts,
            motion_fk(out)[1], motion_fk(p.motion)[1]], float(t.height())


# which of ``outputs``' arrays are lengths (compared relative to the figure's height with ``--tolerance``):
# positions, the drop, and the joints' world positions (FK) of the retarget and of the planted clip; the
# rotations (0, 3) are judged by those positions (a near-straight two-bone IK turns a 1e-16 change of its
# target into ~1e-9 of knee angle, acos's conditioning near a straight leg: the knee moves with it, the foot not)
_LENGTHS = (1, 2, 4, 5, 7, 10, 11)
_ROTATIONS = (0, 3)
_GROUPS = {"retarget positions / height": (1, 2, 10), "planted positions / height": (4, 5, 7, 11),
           "weights": (6,), "retarget rotations": (0,), "planted rotations": (3,)}


def _close(x, y, i, height):
    """``--tolerance``: (same shape and kind, and equal where discrete; the
    max abs difference, relative to ``height`` for lengths, else as is)."""
    if x is None or y is None:
        return x is None and y is None, 0.0
    if x.shape != y.shape or x.dtype != y.dtype:
        return False, float("inf")
    if x.dtype.kind in "biu":
        return bool(np.array_equal(x, y)), 0.0
    d = float(np.max(np.abs(x - y))) if x.size else 0.0
    return bool(np.isfinite(d)), d / height if i in _LENGTHS else d


def _same(x, y) -> bool:
    """Bit for bit: equal values and the same signs of zeros (both None is the same)."""
    if x is None or y is None:
        return x is None and y is None
    return x.shape == y.shape and np.array_equal(x, y) and np.array_equal(np.signbit(x), np.signbit(y))


def equality(tol: float | None = None) -> str:
    """``--equality`` (module doc): one line of counts.  ``tol``: outputs
    within it (lengths relative to the target's height, rotations and
    weights as they are; discrete ones exactly) count as the same, and the
    largest difference is reported."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_composite import real_pairs, suggested
    from morphplayer.io.load import load_motion

    def load(p):
        try:
            return load_motion(p)
        except Exception:  # noqa: BLE001 - a file this tree cannot read is left out, as bench_composite does
            return None
    bvh = lambda n: load(DATA / "bvh" / n)  # noqa: E731
    c01, c12, fox = bvh("01_01.bvh"), bvh("cmu_12_01_walk.bvh"), load(DATA / "gltf" / "Fox.glb")
    fox_map = ROOT / "tests" / "data" / "map_cmu_fox.json"
    jobs = [("01_01 -> 12_01", c01, c12, None), ("01_01 -> Fox", c01, fox, fox_map),
            ("12_01 -> 01_01", c12, c01, None), ("12_01 -> Fox", c12, fox, fox_map)]
    for label, s, t in real_pairs(load):
        pairs = suggested(s, t.skeleton, t)
        if pairs:
            jobs.append((label, s, t, pairs))
    lines = []
    for mode in ("warm", "off"):
        if mode == "off":
            os.environ["MORPHPLAYER_KERNELS"] = "0"
        n = same = 0
        worst = {g: (0.0, "-") for g in _GROUPS}
        discrete_bad = 0
        bad = []
        for label, s, t, pairs in jobs:
            try:
                (a, h), (b, _) = outputs("morphbase", s, t, pairs), outputs("morphplayer", s, t, pairs)
            except Exception as e:  # noqa: BLE001 - both must fail alike
                bad.append(f"{label}: {type(e).__name__}")
                continue
            n += 1
            if tol is None:
                ok = all(_same(x, y) for x, y in zip(a, b))
            else:
                res = [_close(x, y, i, h) for i, (x, y) in enumerate(zip(a, b))]
                for g, idx in _GROUPS.items():
                    d = max(res[i][1] for i in idx)
                    if d > worst[g][0]:
                        worst[g] = (d, label)
                discrete_bad += not all(r[0] for r in res)
                ok = all(r[0] for r in res) and max(r[1] for i, r in enumerate(res) if i not in _ROTATIONS) <= tol
            if ok:
                same += 1
            else:
                bad.append(label)
        kind = "bit-identical" if tol is None else (f"within {tol:g} (worst: " + ", ".join(f"{g} {d:.1e} ({at})" for g, (d, at) in worst.items())
                                                   + f"; shapes or discrete outputs differ on {discrete_bad} pairs)")
        lines.append(f"kernels {mode}: {same} of {n} pairs {kind}" + (f" (not: {', '.join(bad)})" if bad else ""))
    os.environ.pop("MORPHPLAYER_KERNELS", None)
    return "; ".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="a checkout of the code before")
    ap.add_argument("--rows", default="first,cold,newmap,cached")
    ap.add_argument("--targets", default="12_01,Fox")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--wall", action="store_true", help="wall-clock time (parallel kernels), not the thread's CPU")
    ap.add_argument("--equality", action="store_true", help="compare both checkouts' outputs first (module doc)")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="with --equality: outputs within this of the figure's height (lengths; rotations and "
                         "weights absolute; discrete outputs exactly) count as the same")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="morph_ab_"))
    try:
        shutil.copytree(args.base / "morphplayer", tmp / "morphbase",
                        ignore=shutil.ignore_patterns("__pycache__"))
        sys.path.insert(0, str(tmp))
        sys.path.insert(0, str(ROOT))
        load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
        clock = time.perf_counter if args.wall else time.thread_time
        if args.equality:
            for pkg in ("morphbase", "morphplayer"):
                importlib.import_module(f"{pkg}.core.plant_kernels").warm_up(block=True)
            print("equality:", equality(args.tolerance), flush=True)
        print(f"after = {ROOT}, before = {args.base}; best of {args.n} alternated; "
              f"{'wall' if args.wall else 'thread CPU'} time; load {load[0]:.1f}")
        for row in args.rows.split(","):
            for tgt in args.targets.split(","):
                fa, fb = setup("morphbase", row, tgt, args.n), setup("morphplayer", row, tgt, args.n)
                ta, tb = alternated(_timed(fa), _timed(fb), args.n, clock)
                print(f"{row:7s} {tgt:5s} before best {ta.min():7.2f} ms med {np.median(ta):7.2f} | "
                      f"after best {tb.min():7.2f} med {np.median(tb):7.2f} | after/before: best "
                      f"{tb.min() / ta.min():.3f}, median {np.median(tb) / np.median(ta):.3f}, "
                      f"per round {np.median(tb / ta):.3f}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
