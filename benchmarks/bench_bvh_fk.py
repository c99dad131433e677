"""BVH parse and FK of all frames of 01_01.bvh (2752 frames x 31 joints),
against pybvh and bvhio in the same run (ratios).

    .venv/bin/pip install pybvh bvhio      # benchmark-only
    .venv/bin/python benchmarks/bench_bvh_fk.py [--quick]

Each library does what it needs for a usable result: ours parses to
quaternions (Motion) and runs FK to world rotations+positions of every joint;
pybvh parses to Euler arrays and computes node positions
(``frames_to_node_positions``); bvhio builds its joint hierarchy and we read
``PositionWorld`` of every joint at every frame (``loadPose``).
"""
from __future__ import annotations

import sys

from common import DATA, machine, timeit

from morphplayer.core import motion_fk
from morphplayer.io.bvh import read_bvh


def main():
    quick = "--quick" in sys.argv
    path = DATA / "bvh" / "01_01.bvh"
    if not path.exists():
        sys.exit(f"bench_bvh_fk: {path} not found (set MORPHPLAYER_TEST_DATA)")
    rows = []
    m = read_bvh(path)
    ours_parse = timeit(lambda: read_bvh(path))
    ours_fk = timeit(lambda: motion_fk(m))
    rows.append(("morphplayer", ours_parse["median_ms"], ours_fk["median_ms"]))
    try:
        import pybvh
        b = pybvh.read_bvh_file(str(path))
        p = timeit(lambda: pybvh.read_bvh_file(str(path)))
        f = timeit(lambda: pybvh.frames_to_node_positions(b))
        rows.append(("pybvh " + getattr(pybvh, "__version__", ""), p["median_ms"], f["median_ms"]))
    except ImportError:
        print("pybvh not installed: pip install pybvh", file=sys.stderr)
    if not quick:
        try:
            import bvhio
            r = 3
            p = timeit(lambda: bvhio.readAsHierarchy(str(path)), repeat=r, warmup=0)
            root = bvhio.readAsHierarchy(str(path))
            joints = root.layout()
            nframes = m.num_frames

            def bvhio_fk():
                for fr in range(nframes):
                    root.loadPose(fr)
                    for j, _, _ in joints:
                        j.PositionWorld
            f = timeit(bvhio_fk, repeat=r, warmup=0)
            rows.append(("bvhio", p["median_ms"], f["median_ms"]))
        except ImportError:
            print("bvhio not installed: pip install bvhio", file=sys.stderr)
    print(f"machine: {machine()}")
    print(f"file: 01_01.bvh, {m.num_frames} frames x {m.skeleton.num_joints} joints")
    print(f"{'library':<16}{'parse ms':>10}{'FK ms':>10}{'total ms':>10}{'parse x':>9}{'FK x':>8}")
    _, op, of = rows[0]
    for name, p, f in rows:
        print(f"{name:<16}{p:>10.1f}{f:>10.1f}{p + f:>10.1f}{p / op:>9.2f}{f / of:>8.1f}")
    print("(x = time / morphplayer's time in this run: above 1 means morphplayer is faster)")


if __name__ == "__main__":
    main()
