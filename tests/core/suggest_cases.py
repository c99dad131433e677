"""Test cases for ``map suggest``: skeleton variants, reference maps, scoring.

The variants are built at test time from the real CMU skeletons (never copied
into the repo) by the hand-written specs in ``tests/data/suggest/*.json``:
rename joints into another rig's convention, remove joints (their children
keep their world position: the offsets are merged), re-parent, add joints
(leaf markers at end sites, twist bones along a bone, a ground root, IK
bones), rotate / scale the whole figure and randomise the rest local frames
(same geometry).  The reference map of a variant case follows from the specs:
a CMU joint kept in both skeletons pairs with itself under the two renames.
The human <-> quadruped reference is written by hand (``cmu_fox.json``).

Used by ``tests/core/test_suggest.py`` and ``benchmarks/bench_suggest.py``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from morphplayer.core.skeleton import Skeleton, rotate_rest_frames
from morphplayer.core.quat import qnormalize, qrot

SPECS = Path(__file__).resolve().parents[1] / "data" / "suggest"


def load_spec(name: str) -> dict:
    return json.loads((SPECS / f"{name}.json").read_text())


# ------------------------------------------------------------ skeleton editing
def _world(skel: Skeleton):
    wr, wp = skel.rest_world()
    ends = skel.rest_end_positions()
    joints = {}
    for j, n in enumerate(skel.names):
        p = skel.parents[j]
        joints[n] = {"parent": skel.names[p] if p >= 0 else None, "pos": wp[j].copy(), "ends": []}
    for e, p in enumerate(skel.end_parents):
        joints[skel.names[p]]["ends"].append(ends[e].copy())
    return joints


def _build(joints: dict, order: list) -> Skeleton:
    """Skeleton with identity rest rotations from world positions, depth-first."""
    kids = {n: [] for n in order}
    root = None
    for n in order:
        p = joints[n]["parent"]
        if p is None:
            assert root is None, "two roots"
            root = n
        else:
            kids[p].append(n)
    dfs = []

    def walk(n):
        dfs.append(n)
        for c in kids[n]:
            walk(c)
    walk(root)
    idx = {n: i for i, n in enumerate(dfs)}
    parents = [idx[joints[n]["parent"]] if joints[n]["parent"] is not None else -1 for n in dfs]
    pos = np.array([joints[n]["pos"] for n in dfs])
    offsets = pos.copy()
    offsets[1:] = pos[1:] - pos[np.array(parents[1:])]
    end_par, end_off = [], []
    for i, n in enumerate(dfs):
        for e in joints[n]["ends"]:
            end_par.append(i)
            end_off.append(e - pos[i])
    return Skeleton(dfs, parents, offsets, None, np.array(end_par, int), np.array(end_off).reshape(-1, 3))


def edit_skeleton(skel: Skeleton, spec: dict) -> tuple[Skeleton, dict]:
    """Apply a variant spec; returns ``(skeleton, {origin: new name})``.

    A spec with ``"base"`` is applied on top of that spec's variant (names
    in it are the base variant's), origins composed.

    The origin of a kept joint is its original name; of an added joint, where
    it was put (``"end:LeftToeBase"``: at that joint's end site;
    ``"along:LeftArm:0.2"``; ``"at:LeftFoot"``; ``"root"``, ``"ground"``, or
    the spec's own ``"origin"``), so two variants that add a joint at the
    same place (Mixamo's ``HeadTop_End``, Biped's ``HeadNub``; the fingers of
    the full-hand specs, ``"finger:index:2:L"``) pair them in the reference.
    """
    if spec.get("base"):
        skel, first = edit_skeleton(skel, load_spec(spec["base"]))
        rest = {k: v for k, v in spec.items() if k != "base"}
        out, second = edit_skeleton(skel, rest)
        return out, {o: second[n] for o, n in first.items() if n in second} | {
            o: n for o, n in second.items() if o not in first.values()}
    joints = _world(skel)
    order = list(skel.names)
    # Pose changes first (original names): rotate a joint's descendants about it.
    for jname, ang, axis in spec.get("pose", []):
        half = np.radians(ang) / 2
        q = np.concatenate([[np.cos(half)], np.sin(half) * np.asarray(axis, float) / np.linalg.norm(axis)])
        piv = joints[jname]["pos"].copy()
        todo, seen = [jname], []
        while todo:
            n = todo.pop()
            seen.append(n)
            todo.extend(c for c, j in joints.items() if j["parent"] == n)
        for n in seen:
            j = joints[n]
            if n != jname:
                j["pos"] = piv + qrot(q, j["pos"] - piv)
            j["ends"] = [piv + qrot(q, e - piv) for e in j["ends"]]
    for n in spec.get("remove", []):
        j = joints.pop(n)
        order.remove(n)
        for c in joints.values():  # children move up, keeping their world position
            if c["parent"] == n:
                c["parent"] = j["parent"]
        if j["ends"] and j["parent"] is not None:
            joints[j["parent"]]["ends"].extend(j["ends"])
    if spec.get("anonymous") is not None:
        rng = np.random.default_rng(spec["anonymous"])
        perm = rng.permutation(len(order))
        rename = {n: f"Bone.{int(perm[k]):03d}" for k, n in enumerate(order)}
    else:
        rename = dict(spec.get("rename", {}))
        missing = [n for n in order if n not in rename]
        assert not missing, f"spec leaves {missing} without a name"
    joints = {rename[n]: {**j, "parent": rename.get(j["parent"]) if j["parent"] else None}
              for n, j in joints.items()}
    order = [rename[n] for n in order]
    origin = {new: old for old, new in rename.items()}
    # Split bones: a new joint at a fraction of parent -> child, the child below it.
    for a in spec.get("insert", []):
        name, parent, child, f = a["name"], a["parent"], a["child"], float(a["at"])
        assert joints[child]["parent"] == parent, (child, parent)
        pos = joints[parent]["pos"] + f * (joints[child]["pos"] - joints[parent]["pos"])
        joints[name] = {"parent": parent, "pos": pos, "ends": []}
        joints[child]["parent"] = name
        order.insert(order.index(child), name)
        origin[name] = f"split:{origin.get(parent, parent)}:{origin.get(child, child)}:{f}"
    for a in spec.get("add", []):
        name, parent, at = a["name"], a["parent"], a.get("at")
        po = origin.get(parent, parent)
        origin[name] = a.get("origin") or (
            f"at:{origin.get(a['at_joint'])}" if "at_joint" in a else
            at if parent is None else f"{at}:{po}" if isinstance(at, str) else f"along:{po}:{at}")
        if parent is None:  # a new root above the old one
            old = next(n for n in order if joints[n]["parent"] is None)
            pos = joints[old]["pos"].copy()
            if at == "ground":
                pos[1] = min(min(float(j["pos"][1]) for j in joints.values()),
                             min((float(e[1]) for j in joints.values() for e in j["ends"]), default=0.0))
            joints[old]["parent"] = name
            joints[name] = {"parent": None, "pos": pos, "ends": []}
            order.insert(0, name)
            continue
        pj = joints[parent]
        if "at_joint" in a:
            pos = joints[a["at_joint"]]["pos"].copy()
        elif at == "end":  # the new leaf takes the place of the parent's end site
            pos = pj["ends"].pop(0)
        elif at == "parent":
            pos = pj["pos"] + np.asarray(a.get("offset", (0.0, 0.0, 0.0)), float)
        else:
            child = next((joints[n]["pos"] for n in order if joints[n]["parent"] == parent), None)
            if child is None:
                child = pj["ends"][0]
            pos = pj["pos"] + float(at) * (child - pj["pos"])
        joints[name] = {"parent": parent, "pos": pos, "ends": []}
        order.append(name)
    for n, p in spec.get("reparent", {}).items():  # after "add": may hang joints from new ones
        joints[n]["parent"] = p
    s = float(spec.get("scale", 1.0))
    if "rotate" in spec:
        ang, axis = spec["rotate"]
        # (built here: core.quat.qfrom_axis_angle returns 6 components at present)
        half = np.radians(ang) / 2
        q = np.concatenate([[np.cos(half)], np.sin(half) * np.asarray(axis, float) / np.linalg.norm(axis)])
    else:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    for j in joints.values():
        j["pos"] = qrot(q, j["pos"] * s)
        j["ends"] = [qrot(q, e * s) for e in j["ends"]]
    out = _build(joints, order)
    if spec.get("random_rest_frames") is not None:
        rng = np.random.default_rng(spec["random_rest_frames"])
        out = rotate_rest_frames(out, qnormalize(rng.normal(size=(out.num_joints, 4))))
    return out, {o: n for n, o in origin.items()}


# ------------------------------------------------------------ cases
# (name, kind, source, target, reference).  A side is "file" or "file|variant";
# reference "cmu" derives the map from the renames, "fox" from cmu_fox.json.
CASES = [
    ("cmu 02_01 -> cmu 07_01", "within", "bvh/02_01.bvh", "bvh/07_01.bvh", "cmu"),
    ("cmu 07_01 -> cmu 12_01", "within", "bvh/07_01.bvh", "bvh/cmu_12_01_walk.bvh", "cmu"),
    ("cmu 09_01 -> cmu 01_01", "within", "bvh/09_01.bvh", "bvh/01_01.bvh", "cmu"),
    ("cmu 02_01 -> mixamo(07_01)", "within", "bvh/02_01.bvh", "bvh/07_01.bvh|mixamo", "cmu"),
    ("mixamo(07_01) -> cmu 02_01", "within", "bvh/07_01.bvh|mixamo", "bvh/02_01.bvh", "cmu"),
    ("cmu 02_01 -> unreal(12_01)", "within", "bvh/02_01.bvh", "bvh/cmu_12_01_walk.bvh|unreal", "cmu"),
    ("unreal(12_01) -> cmu 02_01", "within", "bvh/cmu_12_01_walk.bvh|unreal", "bvh/02_01.bvh", "cmu"),
    ("mixamo(09_01) -> unreal(07_01)", "within", "bvh/09_01.bvh|mixamo", "bvh/07_01.bvh|unreal", "cmu"),
    ("mixamo_hands(02_01) -> unreal_hands(12_01)", "within", "bvh/02_01.bvh|mixamo_hands",
     "bvh/cmu_12_01_walk.bvh|unreal_hands", "cmu"),
    ("anonymous_hands(02_01) -> unreal_hands(12_01) [unseen]", "unseen", "bvh/02_01.bvh|anonymous_hands",
     "bvh/cmu_12_01_walk.bvh|unreal_hands", "cmu"),
    ("cmu 09_01 -> biped(07_01) [unseen]", "unseen", "bvh/09_01.bvh", "bvh/07_01.bvh|biped", "cmu"),
    ("biped(07_01) -> mixamo(02_01) [unseen]", "unseen", "bvh/07_01.bvh|biped", "bvh/02_01.bvh|mixamo", "cmu"),
    ("cmu 02_01 -> anonymous(07_01) [unseen]", "unseen", "bvh/02_01.bvh", "bvh/07_01.bvh|anonymous", "cmu"),
    ("cmu 12_01 -> rigify(09_01) [unseen]", "unseen", "bvh/cmu_12_01_walk.bvh", "bvh/09_01.bvh|rigify", "cmu"),
    ("rigify(02_01) -> unreal(07_01) [unseen]", "unseen", "bvh/02_01.bvh|rigify", "bvh/07_01.bvh|unreal", "cmu"),
    ("cmu 07_01 -> asym_pose(02_01)", "within", "bvh/07_01.bvh", "bvh/02_01.bvh|asym_pose", "cmu"),
    ("cmu 02_01 -> fox", "cross", "bvh/02_01.bvh", "gltf/Fox.glb", "fox"),
    ("cmu 07_01 -> fox", "cross", "bvh/07_01.bvh", "gltf/Fox.glb", "fox"),
    ("fox -> cmu 12_01", "cross", "gltf/Fox.glb", "bvh/cmu_12_01_walk.bvh", "fox"),
    ("mixamo(02_01) -> fox", "cross", "bvh/02_01.bvh|mixamo", "gltf/Fox.glb", "fox"),
    ("fox -> unreal(07_01)", "cross", "gltf/Fox.glb", "bvh/07_01.bvh|unreal", "fox"),
    ("rigify(12_01) -> fox [unseen]", "cross", "bvh/cmu_12_01_walk.bvh|rigify", "gltf/Fox.glb", "fox"),
    # Held out: written after the code was frozen; first results reported as they came.
    ("cmu 02_01 -> kinect(07_01) [held out]", "unseen", "bvh/02_01.bvh", "bvh/07_01.bvh|kinect", "cmu"),
    ("genesis(12_01) -> cmu 09_01 [held out]", "unseen", "bvh/cmu_12_01_walk.bvh|genesis", "bvh/09_01.bvh", "cmu"),
    ("kinect(02_01) -> genesis(07_01) [held out]", "unseen", "bvh/02_01.bvh|kinect", "bvh/07_01.bvh|genesis", "cmu"),
    ("cmu 07_01 -> fox_edit [held out]", "cross", "bvh/07_01.bvh", "gltf/Fox.glb|fox_edit", "fox"),
    ("genesis(02_01) -> fox [held out]", "cross", "bvh/02_01.bvh|genesis", "gltf/Fox.glb", "fox"),
    ("cmu 02_01 -> anonymous fox [unseen]", "cross", "bvh/02_01.bvh", "gltf/Fox.glb|fox_anonymous", "fox"),
    # Held out, second round: real unnamed human rigs from glTF, map by hand.
    ("cmu 02_01 -> CesiumMan [held out]", "unseen", "bvh/02_01.bvh", "gltf/CesiumMan.glb", "cesium"),
    ("RiggedFigure -> cmu 07_01 [held out]", "unseen", "gltf/RiggedFigure.glb", "bvh/07_01.bvh", "cesium"),
    ("CesiumMan -> RiggedFigure [held out]", "unseen", "gltf/CesiumMan.glb", "gltf/RiggedFigure.glb", "cesium"),
    ("mixamo(09_01) -> CesiumMan [held out]", "unseen", "bvh/09_01.bvh|mixamo", "gltf/CesiumMan.glb", "cesium"),
]


def _default_resolve(rel: str) -> Path:
    """Real data path outside pytest (the benchmark): MORPHPLAYER_TEST_DATA or ../shared/data."""
    import os
    data = Path(os.environ.get("MORPHPLAYER_TEST_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"))
    p = data / rel
    if not p.exists():
        raise FileNotFoundError(p)
    return p


def load_side(side: str, resolve=None):
    """``(skeleton, rename or None)`` for ``"file"`` or ``"file|variant"``."""
    from morphplayer.io.load import load_motion
    resolve = resolve or _default_resolve
    rel, _, variant = side.partition("|")
    skel = load_motion(resolve(rel)).skeleton
    if not variant:
        return skel, None
    return edit_skeleton(skel, load_spec(variant))


def build_case(case, resolve=None):
    """``(source, target, reference pairs, acceptable pairs)`` of a case tuple."""
    name, kind, s_side, t_side, ref = case
    src, rs = load_side(s_side, resolve)
    tgt, rt = load_side(t_side, resolve)
    if ref == "cmu":
        # Joints kept from CMU must pair; joints both variants *added* at one
        # place (end markers such as HeadNub / HeadTop_End) may.
        origins = set(rs or {a for a, _ in load_spec("cmu_cmu")["pairs"]}) | set(rt or ())
        pairs, optional = [], []
        for a in sorted(origins):
            x = a if rs is None else rs.get(a)
            y = a if rt is None else rt.get(a)
            if x is not None and y is not None and x in src.index and y in tgt.index:
                (optional if ":" in a and not a.startswith("finger:") else pairs).append((x, y))
        return src, tgt, pairs, optional
    if ref == "cesium":  # CMU <-> CesiumMan / RiggedFigure (same joint_N layout), or the two figures
        ces = load_spec("cmu_cesium")
        s_cmu, t_cmu = ".bvh" in s_side, ".bvh" in t_side
        if not s_cmu and not t_cmu:
            rel = [(f, f) for _, f in ces["pairs"]]
            return src, tgt, rel, [(f, f) for _, f in ces["acceptable"]]
        ren = rs if s_cmu else rt

        def conv2(lst):
            out = []
            for h, f in lst:
                h2 = h if ren is None else ren.get(h)
                if h2 is not None:
                    out.append((h2, f) if s_cmu else (f, h2))
            return out
        return src, tgt, conv2(ces["pairs"]), conv2(ces["acceptable"])
    fox = load_spec("cmu_fox")
    fox_is_target = "Fox" in t_side
    ren, fren = (rs, rt) if fox_is_target else (rt, rs)

    def conv(lst):
        out = []
        for h, f in lst:
            h2 = h if ren is None else ren.get(h)
            f2 = f if fren is None else fren.get(f)
            if h2 is not None and f2 is not None:
                out.append((h2, f2) if fox_is_target else (f2, h2))
        return out
    return src, tgt, conv(fox["pairs"]), conv(fox.get("acceptable", []))


def evaluate(pairs, reference, acceptable=(), high=0.9) -> dict:
    """Precision / recall of suggested pairs against a reference map.

    A suggested pair is right if it is a reference pair or an ``acceptable``
    alternative; precision = right / suggested.  A reference pair is found if
    it was suggested, or an acceptable alternative sharing one of its joints
    was; recall = found / reference pairs.  ``high_wrong``: wrong pairs with
    confidence above ``high``.
    """
    ref = {tuple(p) for p in reference}
    acc = {tuple(p) for p in acceptable}
    got = {(p.source, p.target): p.confidence for p in pairs}
    right = [p for p in got if p in ref or p in acc]
    wrong = [p for p in got if p not in ref and p not in acc]
    found = [r for r in ref if r in got or any(a in got and (a[0] == r[0] or a[1] == r[1]) for a in acc)]
    missing = sorted(ref - set(found))
    return {"suggested": len(got), "reference": len(ref), "right": len(right),
            "precision": len(right) / len(got) if got else 1.0,
            "recall": len(found) / len(ref) if ref else 1.0,
            "wrong": sorted(wrong), "missing": missing,
            "high_wrong": sorted(p for p in wrong if got[p] > high),
            "min_conf_right": min((got[p] for p in right), default=None),
            "max_conf_wrong": max((got[p] for p in wrong), default=None)}
