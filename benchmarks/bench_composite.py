"""Composite directions at branching joints, over real pairs with suggested maps (issue 10, item 2).

    .venv/bin/python benchmarks/bench_composite.py [--tree DIR] [--frames N] [--verbose] [--chain-fit on|off]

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
chain-aware fit of branching joints, off by default), where the tree has it.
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


def measure(src, tgt_skel, tgt_motion, frames: int):
    """``(chains, pairs)``: ``chains`` = ``[(target joint, chain end, median deg, weight)]``."""
    from morphplayer.core.alignment import align
    from morphplayer.core.correspondence import Mapping, bind_mapping
    from morphplayer.core.fk import motion_fk
    from morphplayer.core.retarget import retarget
    from morphplayer.core.suggest import suggest_mapping
    pairs = [(p.source, p.target) for p in suggest_mapping(src.skeleton, tgt_skel, source_motion=src,
                                                            target_motion=tgt_motion)]
    if not pairs:
        return [], pairs
    step = max(1, src.num_frames // frames)
    src = src.slice(0, None) if step == 1 else _every(src, step)
    b = bind_mapping(Mapping(pairs), src.skeleton, tgt_skel)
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
    return chains, pairs


def _every(m, step):
    from morphplayer.core.motion import Motion
    idx = np.arange(0, m.num_frames, step)
    lp = None if m.local_pos is None else m.local_pos[idx]
    return Motion(m.skeleton, m.fps / step, m.local_rot[idx], m.root_pos[idx], lp, m.name)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tree", default=str(ROOT), help="checkout whose morphplayer package is measured")
    ap.add_argument("--frames", type=int, default=120, help="frames measured per clip (evenly spaced)")
    ap.add_argument("--verbose", action="store_true", help="every chain's figure on stderr")
    ap.add_argument("--json", metavar="OUT", help="write every pair's chains to OUT")
    ap.add_argument("--chain-fit", choices=("on", "off"), help="set alignment.CHAIN_FIT (default: the tree's)")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(args.tree).resolve()))
    warnings.simplefilter("ignore")
    import morphplayer
    import morphplayer.core.alignment as alignment
    if args.chain_fit:
        alignment.CHAIN_FIT = args.chain_fit == "on"
    from morphplayer.errors import InputError
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.load import load_motion
    from morphplayer.resources import assets_dir
    print(f"machine: {machine()}; package: {Path(morphplayer.__file__).parent}; "
          f"chain fit: {getattr(alignment, 'CHAIN_FIT', 'absent')}")

    def load(p):
        try:
            return load_motion(p)
        except InputError as e:
            print(f"  skipped: {e}")
            return None
    cmu_src, cmu_tgt = load(DATA / "bvh" / "02_01.bvh"), load(DATA / "bvh" / "01_01.bvh")
    dog = read_bvh(assets_dir() / "dog.bvh")
    jobs = []
    for name, p in corpus("biped"):
        m = load(p)
        if m is not None:
            jobs += [(f"cmu 02_01 -> {name}", cmu_src, m), (f"{name} -> cmu 01_01", m, cmu_tgt)]
    quads = [("Fox", DATA / "gltf" / "Fox.glb")] + corpus("quadruped")
    for name, p in quads:
        m = load(p)
        if m is not None:
            jobs += [(f"dog -> {name}", dog, m), (f"{name} -> dog", m, dog)]
    rows, every = [], []
    print("| pair | branching chains | median deg | mean deg | worst deg |")
    print("|---|---|---|---|---|")
    for label, s, t in jobs:
        try:
            chains, _ = measure(s, t.skeleton, t, args.frames)
        except Exception as e:  # a pair the suggestion cannot map is reported, not fatal
            print(f"| {label} | error: {type(e).__name__}: {e} | | | |")
            continue
        if not chains:
            print(f"| {label} | 0 | - | - | - |")
            continue
        d = np.array([c[2] for c in chains])
        print(f"| {label} | {len(chains)} | {np.median(d):.1f} | {d.mean():.1f} | {d.max():.1f} |")
        if args.verbose:
            for c in chains:
                print(f"    {c[0]} -> {c[1]}: {c[2]:.1f} deg (weight {c[3]:.0f}; joints on the way "
                      f"{' '.join(f'{x:.1f}' for x in c[4])})", file=sys.stderr)
        rows.append({"pair": label, "chains": chains})
        every += chains
    if every:
        d = np.array([c[2] for c in every])
        w = np.array([c[3] for c in every])
        o = np.argsort(d)
        wmed = d[o][np.searchsorted(np.cumsum(w[o]), 0.5 * w.sum())]
        print(f"\npooled over {len(d)} chains of {len(rows)} pairs: median {np.median(d):.2f}, mean {d.mean():.2f}, "
              f"p90 {np.percentile(d, 90):.2f}, subtree-weighted median {wmed:.2f} / mean {np.average(d, weights=w):.2f} deg")
        a = np.array([x for c in every for x in c[4]] + list(d))
        print(f"every paired joint along the chains ({len(a)}): median {np.median(a):.2f}, mean {a.mean():.2f}, "
              f"p90 {np.percentile(a, 90):.2f} deg")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
