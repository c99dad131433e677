"""How ``map suggest`` grows with the joint count: face rigs, fingers, many joints under one root.

    .venv/bin/python benchmarks/bench_suggest_growth.py [--json]

Skeletons are real ones grown by joints a rig adds in practice, so the
figure stays a body: a CMU man (31 joints) with finger chains and a face rig
(eyelids, lips, brows: leaf chains on the head) up to 250 joints; the
173-joint MakeHuman skeleton against them; and the adversarial case of issue
15, up to 200 joints directly under one root.  Each size is suggested against
the plain CMU man and against itself; the median of 3 runs is reported.
Target (issue 10): under 1 s a pair up to 250 joints.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from common import DATA, ROOT, machine

sys.path.insert(0, str(ROOT))

from morphplayer.core.skeleton import Skeleton  # noqa: E402
from morphplayer.core.suggest import suggest_mapping  # noqa: E402
from morphplayer.io.load import load_motion  # noqa: E402


def grown(base: Skeleton, extra: int, seed: int = 0) -> Skeleton:
    """``base`` plus ``extra`` joints: three-joint leaf chains on the head
    (a face rig) and on the hands (finger segments), mirrored left/right."""
    rng = np.random.default_rng(seed)
    names = list(base.names)
    parents = list(base.parents)
    offsets = [np.asarray(o, float) for o in base.offsets]
    head = base.index["Head"]
    hands = (base.index["LeftHand"], base.index["RightHand"])
    k = 0
    while len(names) - base.num_joints < extra:
        if k % 2 == 0:  # a face chain, mirrored
            d = np.array([abs(rng.normal(0.6, 0.3)), rng.normal(0.5, 0.4), 0.8 + rng.random()])
            for sgn in (1, -1):
                p = head
                for s in range(3):
                    names.append(f"face{k}_{s}_{'L' if sgn > 0 else 'R'}")
                    parents.append(p)
                    offsets.append(d * [sgn, 1, 1] * (0.4 if s else 1.0))
                    p = len(names) - 1
        else:  # a finger chain on each hand
            d = np.array([0.9, rng.normal(0, 0.2), rng.normal(0, 0.4)])
            for sgn, hnd in zip((1, -1), hands):
                p = hnd
                for s in range(3):
                    names.append(f"finger{k}_{s}_{'L' if sgn > 0 else 'R'}")
                    parents.append(p)
                    offsets.append(d * [sgn, 1, 1] * 0.5)
                    p = len(names) - 1
        k += 1
    J = base.num_joints + extra
    return _depth_first(names[:J], parents[:J], np.array(offsets[:J]))


def _depth_first(names, parents, offsets) -> Skeleton:
    kids = {i: [] for i in range(len(names))}
    for i, p in enumerate(parents):
        if p >= 0:
            kids[p].append(i)
    order, stack = [], [0]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(kids[i]))
    new = {o: n for n, o in enumerate(order)}
    return Skeleton([names[i] for i in order], [new[parents[i]] if parents[i] >= 0 else -1 for i in order],
                    offsets[order])


def star(n: int, seed: int = 1) -> Skeleton:
    """``n`` joints directly under one root (issue 15's adversarial case)."""
    rng = np.random.default_rng(seed)
    off = np.concatenate([[np.zeros(3)], rng.normal(size=(n - 1, 3))])
    return Skeleton([f"j{i}" for i in range(n)], [-1] + [0] * (n - 1), off)


def timed(a: Skeleton, b: Skeleton, repeat: int = 3) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        suggest_mapping(a, b)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main():
    man = load_motion(DATA / "bvh" / "02_01.bvh").skeleton
    rows = []
    for extra in (0, 40, 90, 140, 219):
        s = grown(man, extra)
        rows.append(("CMU man + face/fingers", s.num_joints, timed(s, man), timed(s, s)))
    mh = DATA / "corpus" / "files" / "makehuman_default_tpose.bvh"
    if mh.exists():
        m = load_motion(mh).skeleton
        big = grown(man, 219)
        rows.append(("MakeHuman default vs 250-joint man", m.num_joints, timed(m, man), timed(m, big)))
    for n in (40, 100, 200):
        s = star(n)
        rows.append(("joints under one root", n, timed(s, man), timed(s, s)))
    print(f"machine: {machine()}")
    print(f"{'skeleton':<38}{'joints':>7}{'vs CMU man':>12}{'vs itself':>11}")
    for name, J, a, b in rows:
        print(f"{name:<38}{J:>7}{a * 1e3:>10.0f} ms{b * 1e3:>8.0f} ms")
    if "--json" in sys.argv:
        print(json.dumps([{"case": n, "joints": J, "vs_man_s": a, "vs_self_s": b} for n, J, a, b in rows]))


if __name__ == "__main__":
    main()
