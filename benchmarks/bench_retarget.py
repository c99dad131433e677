"""Retarget throughput (frames/s): CMU 01_01 (2752 frames, 31 joints) onto the
12_01 skeleton and onto Fox, against three.js's ``SkeletonUtils.retargetClip``
under Node on the same clip in the same run.

    .venv/bin/python benchmarks/bench_retarget.py [--repeats 20] [--three-dir /tmp/threebench] [--no-three]

Measured (best of ``--repeats``):
- ``cold``: bind the map, align the rest poses, measure the root statistics
  (hip heights, ground) and transfer every frame: a first retarget;
- ``retarget()``: the same call on an already bound mapping, whose alignment
  and per-joint maps are cached (a second clip, or the same clip again,
  through one mapping): statistics and transfer;
- ``pose()``: a prebuilt :class:`Retargeter` transferring all frames (what a
  player pays per frame once the pair is set up);
- three.js: ``retargetClip`` on the same BVH (parsed by three's BVHLoader),
  onto skeletons built from the same names/offsets/rest rotations; for Fox its
  ``names`` option is our map.  three.js copies world rotations without any
  rest-pose alignment, so its Fox result is not a usable retarget: only its
  speed is compared.

three.js is installed with npm into ``--three-dir`` (outside the repository)
when missing; without node/npm the ratio is skipped.

Foot contacts (issue 11, :mod:`morphplayer.core.foot_plant`, on by default in
``morphplayer retarget``) are timed as a third table: the retarget followed by
the contacts step (detection on the source, planting with two-bone IK and the
pelvis drop) on 12_01 and Fox: on first sight of both skeletons (new
Skeleton objects with the same data: every per-skeleton cache misses, the
body reading, IK rig, rest geometry and height tables included), cold (the
body reading's cache alone cleared, as before), through a new mapping
between skeletons already read, and on a bound mapping, against the same
three.js rate (three.js has no contacts).  The contacts step's compiled
kernels (:mod:`morphplayer.core.plant_kernels`: FK, IK, the plants' anchors)
are warmed up first, as the player and ``batch`` do (the one-shot
``morphplayer retarget`` runs their numpy paths, equal to them).  three.js
runs before and after our timings; the ratios take its faster run.
``--cpu`` times that table in CPU time on both sides (our thread's, node's
process's), which a machine shared with other work disturbs far less than
wall time.  To compare two versions of the code on those rows,
``bench_retarget_ab.py --base DIR`` loads both in one process and
alternates their calls (steadier still: both see the same load).

Two more targets exercise issue 10's steps (three.js has no counterpart):
``daz`` (the corpus's Daz-named CMU skeleton, CMU's Spine and Neck in no pair:
composite bones through unpaired joints, :mod:`morphplayer.core.composite`)
and ``knight`` (Quaternius' knight, IK-rooted feet placed at the leg ends,
:mod:`morphplayer.core.ik_rig`).  Every target is also timed as the plain
transfer (composite bones and IK effectors off) in the same run: the
``full/plain`` ratios are what those steps cost.

Joint limits (issue 11, :mod:`morphplayer.core.joint_limits`), onto the
targets with clips of their own (12_01's clip, Fox's three animations):
``derive`` builds the limits from those clips (once per target), ``apply``
limits the whole retargeted clip (the step ``retarget`` runs after the
transfer), timed against ``retarget()`` and ``pose()`` in the same run.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import warnings
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common import best  # noqa: E402  (benchmarks/ is the script's own folder)

import morphplayer.core.plant_kernels as pk  # noqa: E402
import morphplayer.core.retarget as rt  # noqa: E402
from morphplayer.core.correspondence import Mapping, bind_mapping, identity_mapping  # noqa: E402
from morphplayer.core.retarget import build_retargeter, retarget  # noqa: E402
from morphplayer.io.bvh import read_bvh  # noqa: E402
from morphplayer.io.mapfile import read_mapfile  # noqa: E402

DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", ROOT.parent / "shared" / "data"))



def three_js(job: dict, three_dir: Path) -> dict:
    """Run bench_retarget_three.mjs under node; {label: frames/s} or {} if unavailable."""
    if not shutil.which("node"):
        print("three.js: node not found, ratio skipped")
        return {}
    if not (three_dir / "node_modules" / "three").exists():
        if not shutil.which("npm"):
            print("three.js: npm not found, ratio skipped")
            return {}
        three_dir.mkdir(parents=True, exist_ok=True)
        print(f"three.js: installing 'three' into {three_dir} ...", flush=True)
        r = subprocess.run(["npm", "install", "--no-audit", "--no-fund", "--prefix", str(three_dir), "three"],
                           capture_output=True, text=True)
        if r.returncode:
            print(f"three.js: npm install failed, ratio skipped\n{r.stderr[-400:]}")
            return {}
    script = three_dir / "bench_retarget_three.mjs"
    shutil.copyfile(ROOT / "benchmarks" / "bench_retarget_three.mjs", script)
    with tempfile.NamedTemporaryFile("w", suffix=".json", dir=three_dir, delete=False) as f:
        json.dump(job, f)
        job_path = f.name
    try:
        r = subprocess.run(["node", str(script), job_path], capture_output=True, text=True, cwd=three_dir)
    finally:
        os.unlink(job_path)
    if r.returncode:
        print(f"three.js: node failed, ratio skipped\n{r.stderr[-600:]}")
        return {}
    ver = json.loads((three_dir / "node_modules" / "three" / "package.json").read_text())["version"]
    out = {}
    for line in r.stdout.splitlines():
        d = json.loads(line)
        out[d["label"]] = d["frames"] / d["seconds"]
        if "cpu_seconds" in d:
            out[d["label"] + ":cpu"] = d["frames"] / d["cpu_seconds"]
    print(f"three.js r{ver.split('.')[1] if '.' in ver else ver} ({ver}), node {subprocess.run(['node', '--version'], capture_output=True, text=True).stdout.strip()}")
    return out


@contextlib.contextmanager
def plain():
    """The transfer without composite bones and IK effectors (the code before issue 10)."""
    saved = rt.build_composite_plan, rt.ik_effectors
    rt.build_composite_plan, rt.ik_effectors = (lambda al: None), (lambda T, mapped: ())
    try:
        yield
    finally:
        rt.build_composite_plan, rt.ik_effectors = saved


def limb_pairs(fmt):
    """CMU limb names against another naming: ``fmt(cmu side, other side, part)``."""
    out = []
    for s, t in (("Left", 0), ("Right", 1)):
        out += [[f"{s}{p}", fmt(t, p)] for p in ("UpLeg", "Leg", "Foot", "Shoulder", "Arm", "ForeArm", "Hand")]
    return out


def daz_name(side, part):
    return "lr"[side] + {"UpLeg": "Thigh", "Leg": "Shin", "Foot": "Foot", "Shoulder": "Collar", "Arm": "Shldr",
                         "ForeArm": "ForeArm", "Hand": "Hand"}[part]


def knight_name(side, part):
    return {"UpLeg": "UpperLeg", "Leg": "LowerLeg", "Foot": "Foot", "Shoulder": "Shoulder", "Arm": "UpperArm",
            "ForeArm": "LowerArm", "Hand": "Palm"}[part] + (".L", ".R")[side]


def measure(src, tskel, mapping, repeats):
    b = bind_mapping(mapping, src.skeleton, tskel)
    t_call = best(lambda: retarget(src, tskel, b), repeats)
    r = build_retargeter(b, src)
    t_pose = best(lambda: r.pose(src.local_rot, src.root_pos, src.local_pos), repeats)
    t_cold = best(lambda: retarget(src, tskel, bind_mapping(mapping, src.skeleton, tskel)), repeats)
    return t_cold, t_call, t_pose, r


def measure_contacts(src, tskel, mapping, repeats, clock=time.perf_counter):
    """Seconds for retarget + contacts: ``(first sight, cold, new map, cached, result)`` (module doc)."""
    import morphplayer.core.contacts as ct
    from morphplayer.core.foot_plant import plant_contacts
    from morphplayer.core.motion import Motion
    b = bind_mapping(mapping, src.skeleton, tskel)

    def run(bound, s=src):
        r = build_retargeter(bound, s)
        return plant_contacts(r.retarget(), s, bound, hips=(r.h_source, r.h_target), floor=r.ground)

    def cold():
        ct._CHAINS.clear()
        return run(bind_mapping(mapping, src.skeleton, tskel))

    def new_map():
        return run(bind_mapping(mapping, src.skeleton, tskel))
    n = max(3, repeats // 4)
    # First sight: new Skeleton objects (same data) for both sides, so that
    # every per-skeleton cache misses (body reading, IK rig, rest geometry,
    # height tables); made before the clock starts, as a loader would.
    fresh = lambda sk: sk.with_rest_rot(sk.rest_rot)  # noqa: E731
    pairs = iter([(Motion(fresh(src.skeleton), src.fps, src.local_rot, src.root_pos, src.local_pos, src.name),
                   fresh(tskel)) for _ in range(n + 1)])

    def first_sight():
        s, t = next(pairs)
        return run(bind_mapping(mapping, s.skeleton, t), s)
    res = run(b)
    return (best(first_sight, n, clock), best(cold, n, clock), best(new_map, n, clock),
            best(lambda: run(b), repeats, clock), res)


def skel_json(skel, label, names_map, hip):
    return {"label": label, "names": list(skel.names), "parents": skel.parents.tolist(),
            "offsets": skel.offsets.tolist(), "rest_rot": skel.rest_rot.tolist(), "map": names_map, "hip": hip}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--three-dir", type=Path, default=Path(tempfile.gettempdir()) / "threebench")
    ap.add_argument("--no-three", action="store_true")
    ap.add_argument("--cpu", action="store_true",
                    help="time the contacts table in CPU time (ours: the thread's; three.js: the process's), "
                         "steadier than wall time on a loaded machine")
    args = ap.parse_args()

    src_path = DATA / "bvh" / "01_01.bvh"
    src = read_bvh(src_path)
    cases = []
    tgt_m = read_bvh(DATA / "bvh" / "cmu_12_01_walk.bvh")
    tgt = tgt_m.skeleton
    cases.append(("12_01", tgt, identity_mapping(src.skeleton, tgt)))
    clips = {"12_01": [tgt_m.local_rot]}  # the targets' own clips, for the joint limits
    fox_path = DATA / "gltf" / "Fox.glb"
    if fox_path.exists():
        from morphplayer.io.gltf import read_gltf
        fox_asset = read_gltf(fox_path)
        fox = fox_asset.skeleton
        cases.append(("Fox", fox, read_mapfile(ROOT / "tests" / "data" / "map_cmu_fox.json")))
        clips["Fox"] = [m.local_rot for m in fox_asset.animations.values()]
    corpus = DATA / "corpus" / "files"
    if (corpus / "cmu_dazfriendly_03_03.bvh").exists():
        daz = read_bvh(corpus / "cmu_dazfriendly_03_03.bvh").skeleton
        spine = [["Hips", "hip"], ["LowerBack", "abdomen"], ["Spine1", "chest"], ["Neck1", "neck"], ["Head", "head"]]
        cases.append(("daz", daz, Mapping(spine + limb_pairs(daz_name))))
    if (corpus / "quaternius_knight.glb").exists():
        from morphplayer.io.gltf import read_gltf
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kn = read_gltf(corpus / "quaternius_knight.glb").skeleton
        spine = [["Hips", "Body"], ["LowerBack", "Hips"], ["Spine", "Abdomen"], ["Spine1", "Torso"],
                 ["Neck1", "Neck"], ["Head", "Head"]]
        cases.append(("knight", kn, Mapping(spine + limb_pairs(knight_name))))
    F = src.num_frames
    pk.warm_up(block=True)  # the contacts step's compiled FK (numpy when numba is missing or kernels are off)
    print(f"source {src_path.name}: {F} frames, {src.skeleton.num_joints} joints; best of {args.repeats}")

    rows, contacts, job = [], [], {"source_bvh": str(src_path), "repeats": max(3, args.repeats // 4), "targets": [],
                                   "cpu": bool(args.cpu)}
    for label, tskel, mapping in cases:
        if label in ("12_01", "Fox"):
            tmap = {t: s for s, t in bind_mapping(mapping, src.skeleton, tskel).named_pairs()}
            job["targets"].append(skel_json(tskel, label, tmap, "Hips"))
    # three.js before and after our timings: the machine's load moves both, so
    # the ratios take three.js's faster run (the smaller ratio).
    three_runs = [{} if args.no_three else three_js(job, args.three_dir)]
    for label, tskel, mapping in cases:
        t_cold, t_call, t_pose, r = measure(src, tskel, mapping, args.repeats)
        with plain():
            p_cold, p_call, p_pose, _ = measure(src, tskel, mapping, args.repeats)
        steps = []
        if r._plan["composite"] is not None:
            steps.append(f"{len(r._plan['composite'].bones)} composite")
        if r._plan["ik"]:
            steps.append(f"{len(r._plan['ik'])} IK")
        rows.append((label, tskel.num_joints, F / t_cold, F / t_call, F / t_pose, r.direct,
                     (t_cold / p_cold, t_call / p_call, t_pose / p_pose), ", ".join(steps) or "none"))
        if label in ("12_01", "Fox"):
            contacts.append((label, *measure_contacts(src, tskel, mapping, args.repeats,
                                                      time.thread_time if args.cpu else time.perf_counter)))

    three_runs.append({} if args.no_three else three_js(job, args.three_dir))
    three = {k: max(r.get(k, 0.0) for r in three_runs) for k in three_runs[0] if all(k in r for r in three_runs)}
    if three:
        print("three.js f/s before / after our timings: " + ", ".join(
            f"{k} {three_runs[0][k]:,.0f} / {three_runs[1][k]:,.0f}" for k in three if ":" not in k))
    print()
    print(f"{'target':8} {'joints':>6} {'cold f/s':>11} {'retarget() f/s':>15} {'pose() f/s':>12} "
          f"{'three.js f/s':>13}  {'ratio cold / retarget() / pose()':>32}")
    for label, J, fcold, fc, fp, direct, _, _ in rows:
        th = three.get(label)
        ratio = f"{fcold / th:9.1f}x {fc / th:9.1f}x {fp / th:9.1f}x" if th else " " * 32 + "-"
        ths = f"{th:13,.0f}" if th else "            -"
        print(f"{label:8} {J:6d} {fcold:11,.0f} {fc:15,.0f} {fp:12,.0f} {ths}  {ratio}"
              + ("" if direct else "  (general path)"))
    print("\nratio = our frames/s over three.js's, same clip, same run; target >= 25x")
    print(f"\n{'target':8} {'issue-10 steps':>22} {'time full/plain: cold':>22} {'retarget()':>11} {'pose()':>8}")
    for label, J, *_, (rc, rr, rpz), steps in rows:
        print(f"{label:8} {steps:>22} {rc:22.2f} {rr:11.2f} {rpz:8.2f}")
    print("full/plain = time with composite bones and IK effectors over the plain transfer, same run")
    print(f"\n{'target':8} {'contacts: first sight f/s':>26} {'cold f/s':>9} {'new map f/s':>12} "
          f"{'retarget()+contacts f/s':>24} {'ratio first sight / cold / new map / cached':>44}  planted")
    for label, t_first, t_cold, t_map, t_call, res in contacts:
        th = three.get(label + ":cpu" if args.cpu else label)
        ratio = (f"{F / t_first / th:9.1f}x {F / t_cold / th:9.1f}x {F / t_map / th:9.1f}x {F / t_call / th:9.1f}x"
                 if th else " " * 43 + "-")
        print(f"{label:8} {F / t_first:26,.0f} {F / t_cold:9,.0f} {F / t_map:12,.0f} {F / t_call:24,.0f} "
              f"{ratio:>44}  {int(res.target_contacts.any(axis=0).sum())} effectors")
    print("with contacts: the retarget then the contacts step; first sight: new Skeleton objects for both sides "
          "(every per-skeleton cache misses); cold: the body reading (limb chains) of both skeletons cleared; "
          "new map: a new mapping between skeletons already read; ratio over three.js's retargetClip (no "
          f"contacts; its faster run of two); target >= 10x; compiled kernels: {pk.status()['status']}"
          + ("; CPU time on both sides (--cpu)" if args.cpu else ""))
    if args.cpu and three:
        print("three.js f/s in CPU time: " + ", ".join(f"{k} {three[k + ':cpu']:,.0f}" for k in ("12_01", "Fox")
                                                      if k + ":cpu" in three))
    limits_table(src, cases, clips, args.repeats)


def limits_table(src, cases, clips, repeats):
    """The joint limits' cost against the transfer, same run (module docstring)."""
    import numpy as np

    from morphplayer.core.joint_limits_derive import target_limits
    F = src.num_frames
    print(f"\n{'target':8} {'limited':>7} {'derive ms':>10} {'apply ms':>9} {'apply f/s':>12} "
          f"{'past':>5} {'cells past':>10} {'apply/retarget()':>17} {'apply/pose()':>13} {'inside/retarget()':>18}")
    for label, tskel, mapping in cases:
        if label not in clips:
            continue
        b = bind_mapping(mapping, src.skeleton, tskel)
        r = build_retargeter(b, src)
        lr = r.pose(src.local_rot, src.root_pos, src.local_pos)[0]
        t_derive = best(lambda: target_limits(tskel, clips[label]), repeats)
        L = target_limits(tskel, clips[label])
        t_apply = best(lambda: L.apply(tskel, lr), repeats)
        t_call = best(lambda: retarget(src, tskel, b), repeats)
        t_pose = best(lambda: r.pose(src.local_rot, src.root_pos, src.local_pos), repeats)
        # a clip inside every range costs the measuring alone: the target's own first clip, tiled to F frames
        own = clips[label][0]
        own = np.concatenate([own] * (F // own.shape[0] + 1))[:F]
        t_in = best(lambda: L.apply(tskel, own), repeats)
        mask = L.apply(tskel, lr)[1].mask
        past = int(mask.any(axis=0).sum())
        frac = mask[:, L.indices(tskel)].mean()
        print(f"{label:8} {L.num_joints:7d} {t_derive * 1e3:10.2f} {t_apply * 1e3:9.2f} {F / t_apply:12,.0f} "
              f"{past:5d} {frac:10.0%} {t_apply / t_call:17.2f} {t_apply / t_pose:13.2f} {t_in / t_call:18.2f}")
    print("limited = joints with limits; past = joints the clip takes past their range, cells past = "
          "(frame, joint)\ncells past; apply/x = time of the limits step over x's, same run; inside = the "
          "step on the target's own clip (nothing past)")


if __name__ == "__main__":
    main()
