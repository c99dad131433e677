"""What ``--units auto --up auto`` and ``--align-pose auto`` add to a load.

    .venv/bin/python benchmarks/bench_units.py

For each file: ``load`` (``load_motion`` with its rotations read: what FK
needs), ``load + auto`` (``load_placed``: detection of units and up axis,
then the conversion into Y up, metres when it is not the identity) and
``align auto`` (``choose_align_pose(..., "auto")``: the degenerate-rest test,
and the representative frame where it fires).  Medians of 7 runs.
"""
from __future__ import annotations

import sys
import warnings

from common import DATA, machine, timeit

from morphplayer.core.pose_choice import choose_align_pose
from morphplayer.io.load import load_motion, load_placed

FILES = ["bvh/01_01.bvh", "corpus/files/secondlife_bento_tower.bvh", "corpus/files/makehuman_default_tpose.bvh",
         "corpus/files/makehuman_mhx_walk1.bvh", "corpus/files/pybvh_xsens_style_test2.bvh", "gltf/Fox.glb"]


def main() -> int:
    warnings.simplefilter("ignore")
    print(f"machine: {machine()}")
    print("| file | joints x frames | load ms | load + auto ms | align auto ms | placement | align pose |")
    print("|---|---|---|---|---|---|---|")
    for rel in FILES:
        p = DATA / rel
        if not p.exists():
            print(f"| {rel} | (missing) |")
            continue
        load = timeit(lambda: load_motion(p).local_rot, repeat=7, warmup=1)["median_ms"]
        placed = timeit(lambda: load_placed(p)[0].local_rot, repeat=7, warmup=1)["median_ms"]
        m, _, pl = load_placed(p)
        al = timeit(lambda: choose_align_pose(m, "auto"), repeat=7, warmup=1)["median_ms"]
        note = choose_align_pose(m, "auto")[2].split(" (")[0]
        print(f"| {p.name} | {m.skeleton.num_joints} x {m.num_frames} | {load:.1f} | {placed:.1f} | {al:.1f} | "
              f"{pl.unit}, {pl.up} up | {note} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
