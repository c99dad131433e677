"""Composite directions at branching joints, over real pairs with suggested maps (issue 10, item 2).

    .venv/bin/python benchmarks/bench_composite.py [--tree DIR] [--frames N] [--verbose] [--chain-fit on|off|both]

For each pair (source clip -> target skeleton) the map is ``map suggest``'s
(:func:`morphplayer.core.suggest.suggest_mapping`, with both motions), the
source clip is retargeted, and at every *branching* target joint ``j`` (two
or more references in the alignment: its nearest paired descendants) each
reference's *chain end* is found (follow the references while a joint has
exactly one).  The measure is the angle, per frame, between the source's
``j -> end`` and the output's (source side of a joint: the mean of the joints
driving it): the composite direction the body keeps through the joints in no
pair and the single-reference bones below ``j``.  Per chain: the median over
frames; per pair: the median, mean and largest of its chains; pooled: the
same over every chain, and over the chains weighted by their paired subtree
size (how much of the body the chain places).

Pairs: CMU 02_01 onto every corpus biped and each corpus biped onto CMU
01_01's skeleton; the built-in dog onto Fox and every corpus quadruped, and
each of them onto the dog.  ``--tree DIR``: measure the morphplayer package of
another checkout (``/work/main`` for the figures before a change);
``--chain-fit on|off``: :data:`morphplayer.core.alignment.CHAIN_FIT` (the
chain-aware fit of branching joints, on by default), where the tree has it;
``both`` (the default): each pair's map is suggested once and measured with the
plain fit (off) then the chain-aware one (on), side by side, with each pair's
alignment time (CPU, best of 5) under both.
"""
from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from common import DATA, ROOT, machine


def dirs_deg(a, b):
    """Angle (degrees) between direction rows (atan2: precise near zero)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def corpus(kind: str) -> list:
    out = []
    for lf in sorted((DATA / "corpus" / "labels").glob("*.json")):
        doc = json.loads(lf.read_text())
        if doc["kind"] == kind:
            out.append((lf.stem, DATA / "corpus" / doc["file"]))
    return out


def suggested(src, tgt_skel, tgt_motion) -> list:
    from morphplayer.core.suggest import suggest_mapping
    return [(p.source, p.target) for p in suggest_mapping(src.skeleton, tgt_skel, source_motion=src,
                                                           target_motion=tgt_motion)]


def align_seconds(b, repeats: int = 5) -> float:
    """CPU seconds of one alignment of bound mapping ``b`` (its cache cleared), best of ``repeats``."""
    import time
    from morphplayer.core.alignment import align
    best = float("inf")
    for _ in range(repeats):
        b.cache.clear()
        t0 = time.process_time()
        align(b)
        best = min(best, time.process_time() - t0)
    b.cache.clear()
    return best


def measure(src, tgt_skel, tgt_motion, frames: int, pairs=None):
    """``(chains, pairs, align seconds)``: ``chains`` = ``[(target joint, chain end, median deg, weight,
    along)]``; ``pairs``: the map (suggested when None)."""
    from morphplayer.core.alignment import align
    from morphplayer.core.correspondence import Mapping, bind_mapping
    from morphplayer.core.fk import motion_fk
    from morphplayer.core.retarget import retarget
    if pairs is None:
        pairs = suggested(src, tgt_skel, tgt_motion)
    if not pairs:
        return [], pairs, 0.0
    step = max(1, src.num_frames // frames)
    src = src.slice(0, None) if step == 1 else _every(src, step)
    b = bind_mapping(Mapping(pairs), src.skeleton, tgt_skel)
    secs = align_seconds(b)
    al = align(b)
    out = retarget(src, tgt_skel, b)
    _, ps = motion_fk(src)
    _, pt = motion_fk(out)
    T = tgt_skel.num_joints
    cnt = np.zeros(T)
    np.add.at(cnt, b.tgt_idx, 1.0)
    psrc = np.zeros((ps.shape[0], T, 3))
    np.add.at(psrc, (slice(None), b.tgt_idx), ps[:, b.src_idx])  # many-to-one: the mean of the drivers
    psrc /= np.maximum(cnt, 1.0)[None, :, None]
    mapped = cnt > 0
    from morphplayer.core.correspondence import ancestor_matrix
    anc = ancestor_matrix(tgt_skel)  # anc[a, d]: a is a strict ancestor of d
    chains = []
    for j in range(T):
        refs = al.refs[j]
        if len(refs) < 2:
            continue
        for d in refs:
            e, along = d, [d]
            while len(al.refs[e]) == 1:
                e = al.refs[e][0]
                along.append(e)
            deg = dirs_deg(psrc[:, e] - psrc[:, j], pt[:, e] - pt[:, j])
            w = 1.0 + float(mapped[anc[d]].sum())
            mid = [float(np.median(dirs_deg(psrc[:, p] - psrc[:, j], pt[:, p] - pt[:, j]))) for p in along[:-1]]
            chains.append((tgt_skel.names[j], tgt_skel.names[e], float(np.median(deg)), w, mid))
    return chains, pairs, secs


def _every(m, step):
    from morphplayer.core.motion import Motion
    idx = np.arange(0, m.num_frames, step)
    lp = None if m.local_pos is None else m.local_pos[idx]
    return Motion(m.skeleton, m.fps / step, m.local_rot[idx], m.root_pos[idx], lp, m.name)


def pooled(every) -> str:
    d = np.array([c[2] for c in every])
    w = np.array([c[3] for c in every])
    o = np.argsort(d)
    wmed = d[o][np.searchsorted(np.cumsum(w[o]), 0.5 * w.sum())]
    a = np.array([x for c in every for x in c[4]] + list(d))
    return (f"{len(d)} chains: median {np.median(d):.2f}, mean {d.mean():.2f}, p90 {np.percentile(d, 90):.2f}, "
            f"subtree-weighted median {wmed:.2f} / mean {np.average(d, weights=w):.2f} deg; every paired joint "
            f"along the chains ({len(a)}): median {np.median(a):.2f}, mean {a.mean():.2f}, "
            f"p90 {np.percentile(a, 90):.2f} deg")


def real_pairs(load) -> list:
    """``(label, source, target)`` motions: CMU 02_01 onto every corpus biped
    and each biped onto CMU 01_01, the built-in dog onto Fox and every corpus
    quadruped and back; ``load(path)`` gives a Motion or None (left out)."""
    from morphplayer.io.bvh import read_bvh
    from morphplayer.resources import assets_dir
    cmu_src, cmu_tgt = load(DATA / "bvh" / "02_01.bvh"), load(DATA / "bvh" / "01_01.bvh")
    dog = read_bvh(assets_dir() / "dog.bvh")
    jobs = []
    for name, p in corpus("biped"):
        m = load(p)
        if m is not None:
            jobs += [(f"cmu 02_01 -> {name}", cmu_src, m), (f"{name} -> cmu 01_01", m, cmu_tgt)]
    for name, p in [("Fox", DATA / "gltf" / "Fox.glb")] + corpus("quadruped"):
        m = load(p)
        if m is not None:
            jobs += [(f"dog -> {name}", dog, m), (f"{name} -> dog", m, dog)]
    return jobs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tree", default=str(ROOT), help="checkout whose morphplayer package is measured")
    ap.add_argument("--frames", type=int, default=120, help="frames measured per clip (evenly spaced)")
    ap.add_argument("--verbose", action="store_true", help="every chain's figure on stderr")
    ap.add_argument("--json", metavar="OUT", help="write every pair's chains to OUT")
    ap.add_argument("--chain-fit", choices=("on", "off", "both"), default="both",
                    help="alignment.CHAIN_FIT: one setting, or both side by side (default)")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(args.tree).resolve()))
    warnings.simplefilter("ignore")
    import morphplayer
    import morphplayer.core.alignment as alignment
    has = hasattr(alignment, "CHAIN_FIT")
    settings = [None] if not has else [False, True] if args.chain_fit == "both" else [args.chain_fit == "on"]
    from morphplayer.errors import InputError
    from morphplayer.io.load import load_motion
    print(f"machine: {machine()}; package: {Path(morphplayer.__file__).parent}; "
          f"chain fit: {'absent' if not has else ' / '.join('on' if x else 'off' for x in settings)}")

    def load(p):
        try:
            return load_motion(p)
        except InputError as e:
            print(f"  skipped: {e}")
            return None
    jobs = real_pairs(load)
    rows, every = [], {x: [] for x in settings}
    secs = {x: 0.0 for x in settings}
    tag = " / ".join("on" if x else "off" for x in settings) if has else ""
    print(f"| pair | branching chains | median deg {tag} | mean deg {tag} | worst deg {tag} | align ms {tag} |")
    print("|---|---|---|---|---|---|")
    for label, s, t in jobs:
        try:
            pairs = suggested(s, t.skeleton, t)
            got = {}
            for x in settings:
                if x is not None:
                    alignment.CHAIN_FIT = x
                got[x] = measure(s, t.skeleton, t, args.frames, pairs)
        except Exception as e:  # a pair the suggestion cannot map is reported, not fatal
            print(f"| {label} | error: {type(e).__name__}: {e} | | | | |")
            continue
        chains = {x: got[x][0] for x in settings}
        first = chains[settings[0]]
        if not first:
            print(f"| {label} | 0 | - | - | - | - |")
            continue
        d = {x: np.array([c[2] for c in chains[x]]) for x in settings}

        def cell(f, fmt="{:.1f}"):
            return " / ".join(fmt.format(f(d[x])) for x in settings)
        ms = " / ".join(f"{1e3 * got[x][2]:.2f}" for x in settings)
        print(f"| {label} | {len(first)} | {cell(np.median)} | {cell(np.mean)} | {cell(np.max)} | {ms} |")
        if args.verbose:
            for x in settings:
                for c in chains[x]:
                    print(f"    [{'on' if x else 'off'}] {c[0]} -> {c[1]}: {c[2]:.1f} deg (weight {c[3]:.0f}; "
                          f"joints on the way {' '.join(f'{v:.1f}' for v in c[4])})", file=sys.stderr)
        rows.append({"pair": label, "chains": {("on" if x else "off"): chains[x] for x in settings}})
        for x in settings:
            every[x] += chains[x]
            secs[x] += got[x][2]
    print()
    for x in settings:
        if every[x]:
            name = "absent" if x is None else "on" if x else "off"
            print(f"chain fit {name}: pooled over {len([r for r in rows])} pairs, {pooled(every[x])}; "
                  f"alignment {1e3 * secs[x]:.1f} ms CPU in all (best of 5 per pair)")
    if len(settings) == 2 and secs[False] > 0:
        print(f"alignment time on / off: {secs[True] / secs[False]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
