"""BVH parse and FK of all frames of 01_01.bvh (2752 frames x 31 joints),
against pybvh and bvhio in the same run (ratios).

    .venv/bin/pip install pybvh bvhio      # benchmark-only
    .venv/bin/python benchmarks/bench_bvh_fk.py [--quick] [--floor]

Each library does what it needs for a usable result: ours parses to a
Motion and runs FK to world rotations+positions of every joint; pybvh parses
to Euler arrays and computes node positions (``frames_to_node_positions``);
bvhio builds its joint hierarchy and we read ``PositionWorld`` of every joint
at every frame (``loadPose``).

Our Motion defers the Euler -> quaternion conversion to the first read of its
rotations (pybvh keeps Euler angles and converts inside every FK call).  So
that no cost hides between the columns, ours is timed three ways:

- ``parse``: ``read_bvh`` (text to a Motion, conversion still deferred);
- ``FK first``: FK of a freshly read Motion, conversion included: the
  like-for-like figure against pybvh's FK, which converts every time;
- ``FK``: FK again on the same Motion (what a player pays per evaluation).

``parse + FK first`` is the time from file to world positions.  Ours and
pybvh's are timed round-robin (one call of each in turn) so that drift on a
shared machine hits both alike.

``--floor`` also times the text -> float step alone (the frame block, ~264k
numbers) with ``numpy.loadtxt``, ``numpy.fromstring``, ``bytes.split`` + ``numpy.array``
and, where installed, ``pyarrow.csv`` and
``pandas.read_csv``: the floor any parse of this file stands on.
"""
from __future__ import annotations

import io
import sys
import time

import numpy as np

from common import DATA, machine, timeit

from morphplayer.core import motion_fk
from morphplayer.io.bvh import read_bvh


def round_robin(fns: dict, repeat: int = 21, warmup: int = 2) -> dict:
    """Median ms of each function, calling them in turn ``repeat`` times."""
    ts = {k: [] for k in fns}
    for r in range(warmup + repeat):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            if r >= warmup:
                ts[k].append(time.perf_counter() - t)
    return {k: float(np.median(v)) * 1e3 for k, v in ts.items()}


def floor(path) -> list:
    """Text -> float of the frame block alone, by each parser available."""
    raw = path.read_bytes()
    i = raw.find(b"Frame Time")
    body = raw[raw.find(b"\n", i) + 1:]
    ref = np.loadtxt(io.BytesIO(body), comments=None)
    fns = {"numpy.loadtxt": lambda: np.loadtxt(io.BytesIO(body), comments=None),
           # numpy's other C readers: whitespace-separated text to a flat array, and
           # Python's split with numpy's str -> float (what a token-wise parser pays)
           "numpy.fromstring(sep=' ')": lambda: np.fromstring(body, sep=" ").reshape(ref.shape),
           "numpy.array(bytes.split())": lambda: np.array(body.split(), np.float64).reshape(ref.shape)}
    try:
        import pyarrow.csv as pc
        trimmed = body.replace(b" \n", b"\n")  # CMU rows end in a space; arrow wants one delimiter

        def arrow():
            t = pc.read_csv(io.BytesIO(trimmed), read_options=pc.ReadOptions(autogenerate_column_names=True),
                            parse_options=pc.ParseOptions(delimiter=" "))
            return np.column_stack([c.to_numpy() for c in t.columns])
        assert np.array_equal(arrow(), ref)
        fns["pyarrow.csv " + __import__("pyarrow").__version__] = arrow
    except ImportError:
        print("pyarrow not installed: pip install pyarrow (optional, --floor only)", file=sys.stderr)
    try:
        import pandas as pd

        def pandas():
            return pd.read_csv(io.BytesIO(body), sep=r"\s+", header=None, engine="c").to_numpy()
        assert np.array_equal(pandas(), ref)
        fns["pandas.read_csv " + pd.__version__] = pandas
    except ImportError:
        print("pandas not installed: pip install pandas (optional, --floor only)", file=sys.stderr)
    return list(round_robin(fns, repeat=15).items())


def main():
    quick = "--quick" in sys.argv
    path = DATA / "bvh" / "01_01.bvh"
    if not path.exists():
        sys.exit(f"bench_bvh_fk: {path} not found (set MORPHPLAYER_TEST_DATA)")
    m = read_bvh(path)
    m.local_rot  # resolved: "FK" below is FK alone
    parse = {"morphplayer": lambda: read_bvh(path)}
    first = {"morphplayer": lambda: motion_fk(read_bvh(path))}   # file -> world positions
    again = {"morphplayer": lambda: motion_fk(m)}
    try:
        import pybvh
        b = pybvh.read_bvh_file(str(path))
        name = "pybvh " + getattr(pybvh, "__version__", "")
        parse[name] = lambda: pybvh.read_bvh_file(str(path))
        first[name] = lambda: pybvh.frames_to_node_positions(pybvh.read_bvh_file(str(path)))
        again[name] = lambda: pybvh.frames_to_node_positions(b)
    except ImportError:
        print("pybvh not installed: pip install pybvh", file=sys.stderr)
    tp, tf, ta = round_robin(parse), round_robin(first), round_robin(again)
    # (name, parse, FK like for like, FK again): ours "FK first" = file->positions - parse
    rows = [(k, tp[k], tf[k] - tp[k], ta[k]) for k in parse]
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
            f = timeit(bvhio_fk, repeat=r, warmup=0)["median_ms"]
            rows.append(("bvhio", p["median_ms"], f, f))
        except ImportError:
            print("bvhio not installed: pip install bvhio", file=sys.stderr)
    print(f"machine: {machine()}")
    print(f"file: 01_01.bvh, {m.num_frames} frames x {m.skeleton.num_joints} joints")
    print(f"{'library':<16}{'parse ms':>10}{'FK first':>10}{'FK again':>10}{'file->pos':>11}"
          f"{'parse x':>9}{'first x':>9}{'again x':>9}{'total x':>9}")
    _, op, of, oa = rows[0]
    for name, p, f, a in rows:
        print(f"{name:<16}{p:>10.1f}{f:>10.1f}{a:>10.1f}{p + f:>11.1f}"
              f"{p / op:>9.2f}{f / of:>9.1f}{a / oa:>9.1f}{(p + f) / (op + of):>9.2f}")
    print("FK first: ours = FK of a freshly read Motion (pays the deferred Euler->quaternion\n"
          "conversion); pybvh converts in every FK, so its two FK columns measure the same thing.\n"
          "x = time / morphplayer's time in this run: above 1 means morphplayer is faster.")
    if "--floor" in sys.argv:
        print("\ntext -> float of the frame block alone (264k numbers), round-robin:")
        for name, ms in floor(path):
            print(f"  {name:<24}{ms:>8.1f} ms")


if __name__ == "__main__":
    main()
