"""Foot skate before and after the contacts step, on real pairs of different proportions.

    MORPHPLAYER_TEST_DATA=../shared/data .venv/bin/python benchmarks/bench_contacts.py

For each pair (a source clip retargeted onto another figure, both in the
canonical frame, as ``morphplayer retarget`` does): the source's own foot
skate, the target's without contacts (the pure transfer) and with them
(:func:`morphplayer.core.foot_plant.plant_contacts`), the lowest effector
height above the floor without and with, the largest pelvis drop, and the
time of the contacts step next to the retarget's (best of ``--repeats``;
``--numpy``: with the compiled kernels of :mod:`morphplayer.core.plant_kernels`
off, the numpy paths they replace).

Foot skate: the median horizontal speed of a planted effector over the
source's contact frames (the target's effectors over the frames they take
from their source partners), in hip heights per second of that figure.
Goal: target after <= source; no effector below the floor (>= 0).
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common import best  # noqa: E402  (benchmarks/ is the script's own folder)


from morphplayer.core.contacts import effector_points, foot_skate, limb_chains  # noqa: E402
from morphplayer.core.correspondence import Mapping, bind_either_way, identity_mapping  # noqa: E402
from morphplayer.core.fk import motion_fk  # noqa: E402
from morphplayer.core.foot_plant import plant_contacts  # noqa: E402
from morphplayer.core.motion import Motion  # noqa: E402
from morphplayer.core.retarget import build_retargeter  # noqa: E402
from morphplayer.core.suggest import suggest_mapping  # noqa: E402
from morphplayer.io.load import load_placed  # noqa: E402
from morphplayer.io.mapfile import read_mapfile  # noqa: E402
from morphplayer.resources import asset_path  # noqa: E402

DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", ROOT.parent / "shared" / "data"))


def pairs():
    bvh, corpus = DATA / "bvh", DATA / "corpus" / "files"
    return [
        ("CMU 12_01 -> 01_01 (longer legs)", bvh / "cmu_12_01_walk.bvh", bvh / "01_01.bvh", "identity"),
        ("CMU 01_01 -> 12_01 (shorter legs)", bvh / "01_01.bvh", bvh / "cmu_12_01_walk.bvh", "identity"),
        ("built-in dog -> built-in man", asset_path("dog.bvh"), asset_path("human.bvh"),
         asset_path("dog_to_human.map.json")),
        ("CMU 12_01 -> Khronos Fox", bvh / "cmu_12_01_walk.bvh", DATA / "gltf" / "Fox.glb",
         ROOT / "tests" / "data" / "map_cmu_fox.json"),
        ("CMU 12_01 -> corpus horse", bvh / "cmu_12_01_walk.bvh", corpus / "quaternius_horse.glb", "suggest"),
        ("built-in dog -> corpus horse", asset_path("dog.bvh"), corpus / "quaternius_horse.glb", "suggest"),
    ]



def measure(src_p, tgt_p, how, repeats):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src, tgt = load_placed(src_p)[0], load_placed(tgt_p)[0]
    if how == "identity":
        mapping = identity_mapping(src.skeleton, tgt.skeleton)
    elif how == "suggest":
        mapping = Mapping([[p.source, p.target] for p in suggest_mapping(src.skeleton, tgt.skeleton)])
    else:
        mapping = read_mapfile(how)
    b, _ = bind_either_way(mapping, src.skeleton, tgt.skeleton)
    r = build_retargeter(b, src)

    def transfer():
        return Motion(tgt.skeleton, src.fps, *r.pose(src.local_rot, src.root_pos, src.local_pos), src.name)
    out = transfer()

    def plant():
        return plant_contacts(out, src, b, hips=(r.h_source, r.h_target), floor=r.ground)
    res = plant()
    t_transfer, t_plant = best(transfer, repeats), best(plant, repeats)
    s_skate = foot_skate(motion_fk(src)[1][:, res.source_points], res.source_contacts, src.fps, res.source_hip)
    pts = effector_points(limb_chains(tgt.skeleton)[0])
    before, after = motion_fk(out)[1], motion_fk(res.motion)[1]
    skate = [foot_skate(p[:, res.target_points], res.target_contacts, src.fps, res.target_hip)
             for p in (before, after)]
    low = [float((p[:, pts, 1] - res.target_floor).min() / res.target_hip) for p in (before, after)]
    return dict(frames=src.num_frames, src=s_skate, before=skate[0], after=skate[1], low_before=low[0],
                low_after=low[1], drop=float(res.drop.max() / res.target_hip),
                planted=int(res.target_contacts.any(axis=0).sum()), t_transfer=t_transfer, t_plant=t_plant)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--numpy", action="store_true", help="time the numpy paths (the compiled kernels off)")
    args = ap.parse_args()
    if args.numpy:
        os.environ["MORPHPLAYER_KERNELS"] = "0"
    from morphplayer.core import plant_kernels
    plant_kernels.warm_up(block=True)  # the contacts step's compiled FK and IK (numpy without numba)
    print(f"contacts kernels: {'off (numpy)' if plant_kernels.kernel() is None else 'compiled'}")
    print(f"{'pair':36} {'frames':>6} {'skate: source':>13} {'target before':>13} {'after':>9} "
          f"{'lowest effector before':>22} {'after':>8} {'pelvis drop':>11} {'planted':>7} "
          f"{'transfer ms':>11} {'contacts ms':>11}")
    for label, s, t, how in pairs():
        if not (Path(s).exists() and Path(t).exists()):
            print(f"{label:36} (missing data: skipped)")
            continue
        m = measure(s, t, how, args.repeats)
        ok = m["planted"] == 0 or (m["after"] <= m["src"] + 1e-9 and m["low_after"] >= -1e-9)
        print(f"{label:36} {m['frames']:6d} {m['src']:13.4f} {m['before']:13.4f} {m['after']:9.2g} "
              f"{m['low_before']:22.4f} {m['low_after']:8.2g} {m['drop']:11.3f} {m['planted']:7d} "
              f"{m['t_transfer'] * 1e3:11.2f} {m['t_plant'] * 1e3:11.2f}" + ("" if ok else "  GOAL MISSED")
              + ("  (nothing planted: no effector of the target comes near its floor)" if not m["planted"] else ""))
    print("skate in hip heights per second (median over contact frames); lowest effector and pelvis drop in "
          "hip heights above the floor / of the hip height")


if __name__ == "__main__":
    main()
