"""The committed built-in characters (assets/): what they must be and do.

Loads the committed files (BVH through our reader, GLB through pygltflib
and a small accessor decoder, independent of our glTF reader), so a change to
the generator that is not rebuilt, or a rebuild that changes bytes, fails.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from morphplayer.assetgen.gait import DOG_DUTY, DOG_PERIOD, DOG_SPEED, HUMAN_PERIOD, HUMAN_SPEED
from morphplayer.assetgen.skeletons import CMU_NAMES, DOG_LEGS, HUMAN_LEGS
from morphplayer.core.fk import end_site_positions, fk, motion_fk, world_matrices
from morphplayer.io.bvh import read_bvh
from morphplayer.resources import assets_dir
from tests.io.test_gltf_write import check_glb, qdiff

A = assets_dir()
FILES = ["human.bvh", "human.glb", "dog.bvh", "dog.glb", "shark.bvh", "shark.glb", "dog_to_human.map.json",
         "shark_to_human.map.json", "human_to_shark.map.json", "demo.scene.json",
         "scenes/dog-to-man.scene.json", "scenes/dog-on-man.scene.json", "scenes/shark-on-man.scene.json",
         "scenes/man-on-shark.scene.json"]
LEGS = {"human": HUMAN_LEGS, "dog": DOG_LEGS}
PERIOD = {"human": HUMAN_PERIOD, "dog": DOG_PERIOD}
SPEED = {"human": HUMAN_SPEED, "dog": DOG_SPEED}
CHARS = ["human", "dog"]                 # the walkers
ALL = ["human", "dog", "shark"]          # every built-in character (the shark's own tests: test_shark.py)
CLIP = {"human": "Walk", "dog": "Walk", "shark": "Swim"}


@pytest.fixture(scope="module")
def bvh():
    return {c: read_bvh(A / f"{c}.bvh") for c in ALL}


@pytest.fixture(scope="module")
def glb():
    out = {}
    for c in ALL:
        g, acc = check_glb(A / f"{c}.glb")
        prim = g.meshes[0].primitives[0]
        at = prim.attributes
        out[c] = dict(g=g, acc=acc, pos=acc(at.POSITION).astype(np.float64),
                      tri=acc(prim.indices).reshape(-1, 3).astype(np.int64),
                      joints=acc(at.JOINTS_0).astype(np.int64), weights=acc(at.WEIGHTS_0).astype(np.float64),
                      ib=acc(g.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1),
                      has_second_set=getattr(at, "JOINTS_1", None) is not None,
                      color=g.materials[prim.material].pbrMetallicRoughness.baseColorFactor)
    return out


def _end(skel, joint_name):
    """Index of the end site under ``joint_name``."""
    return int(np.nonzero(skel.end_parents == skel.joint(joint_name))[0][0])


def _runs(mask):
    """(start, stop) of runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


# ------------------------------------------------------------- skeletons
def test_human_has_cmu_names_and_order(bvh):
    sk = bvh["human"].skeleton
    assert sk.names == CMU_NAMES and len(sk.names) == 31


def test_human_hierarchy_equals_cmu_file(bvh, data):
    cmu = read_bvh(data("bvh/02_01.bvh")).skeleton
    sk = bvh["human"].skeleton
    assert sk.names == cmu.names
    assert np.array_equal(sk.parents, cmu.parents)
    assert np.array_equal(sk.end_parents, cmu.end_parents)


def test_sizes_and_facing(bvh, glb):
    sk = bvh["human"].skeleton
    wr, wp = sk.rest_world()
    ends = sk.rest_end_positions()
    pos = glb["human"]["pos"]
    assert abs(pos[:, 1].max() - 1.75) < 0.175 and abs(pos[:, 1].min()) < 0.005
    assert abs(sk.height() - 1.75) < 0.175
    toe, ankle = ends[_end(sk, "LeftToeBase")], wp[sk.joint("LeftFoot")]
    assert toe[2] > ankle[2] + 0.1                      # feet point +Z
    assert wp[sk.joint("LeftArm"), 0] > 0.1 > -0.1 > wp[sk.joint("RightArm"), 0]   # left is +X

    dk = bvh["dog"].skeleton
    wr, wp = dk.rest_world()
    ends = dk.rest_end_positions()
    pos = glb["dog"]["pos"]
    scap = wp[dk.joint("FrontLeftShoulder")]
    withers = pos[np.abs(pos[:, 2] - scap[2]) < 0.02, 1].max()
    assert abs(withers - 0.6) < 0.06
    assert abs(pos[:, 1].min()) < 0.005
    nose, tail = ends[_end(dk, "Nose")], ends[_end(dk, "Tail5")]
    assert nose[2] > wp[dk.joint("Chest"), 2] > wp[0, 2] > tail[2]   # body along +Z
    assert len([n for n in dk.names if n.startswith("Tail")]) >= 4


def test_end_sites_at_leaves(bvh):
    for c in ALL:
        sk = bvh[c].skeleton
        leaves = [j for j in range(sk.num_joints) if not np.any(sk.parents == j)]
        assert sorted(sk.end_parents.tolist()) == leaves


# ----------------------------------------------------------------- walks
@pytest.mark.parametrize("c", CHARS)
def test_walk_loops_and_moves_at_constant_speed(bvh, c):
    m = bvh[c]
    N = int(round(PERIOD[c] * m.fps))
    F = m.num_frames
    assert (F - 1) % N == 0 and (F - 1) // N >= 4 and m.duration >= 3.9
    # Pose at t=0 equals pose at t=duration (root displacement excluded) ...
    assert np.all(qdiff(m.local_rot[0], m.local_rot[-1]) < 1e-5)
    assert np.allclose(m.root_pos[0, :2], m.root_pos[-1, :2], atol=1e-5)
    # ... and every frame repeats one cycle later, advanced by one stride.
    assert np.all(qdiff(m.local_rot[:-N], m.local_rot[N:]) < 1e-5)
    step = m.root_pos[N:] - m.root_pos[:-N]
    stride = SPEED[c] * PERIOD[c]
    assert np.allclose(step, [0.0, 0.0, stride], atol=1e-5)
    # Root moves forward at a constant speed, with a small bob.
    dz = np.diff(m.root_pos[:, 2])
    assert np.allclose(dz, SPEED[c] / m.fps, atol=1e-5)
    bob = np.ptp(m.root_pos[:, 1])
    assert 0.003 < bob < 0.08
    # Seamless loop sampling: just before the end equals just after the start.
    lr_a, rp_a, _ = m.sample(m.duration - 1e-4, mode="loop")
    lr_b, rp_b, _ = m.sample(1e-4, mode="loop")
    assert np.all(qdiff(lr_a, lr_b) < 2e-3)


@pytest.mark.parametrize("c", CHARS)
def test_stance_feet_stay_planted_and_reach_the_ground(bvh, c):
    m = bvh[c]
    sk = m.skeleton
    wr, wp = motion_fk(m)
    ends = end_site_positions(sk, wr, wp)
    frac = []
    for key, leg in LEGS[c].items():
        e = ends[:, _end(sk, leg.ball)]
        h = e[:, 1]
        assert abs(h.min()) < 0.01, f"{key} never reaches the ground"
        assert h.min() > -0.01, f"{key} goes through the ground"
        speed = np.linalg.norm(np.diff(e, axis=0), axis=1) * m.fps
        stance = (h < 0.003) & (np.concatenate([speed, speed[-1:]]) < 0.2)
        runs = [r for r in _runs(stance) if r[1] - r[0] >= 3]
        assert len(runs) >= 4, f"{key}: {len(runs)} stance phases"
        for a, b in runs:
            drift = np.linalg.norm(e[a:b] - e[a], axis=1).max()
            assert drift < 0.015, f"{key} slides {drift * 100:.2f} cm in frames {a}..{b}"
        frac.append(stance.mean())
    duty = 0.62 if c == "human" else DOG_DUTY
    assert np.allclose(frac, duty, atol=0.1)


def test_human_arms_swing_opposite_to_legs(bvh):
    m = bvh["human"]
    sk = m.skeleton
    wr, wp = motion_fk(m)
    rel = wp[:, :, 2] - wp[:, :1, 2]
    for side, other in (("Left", "Right"), ("Right", "Left")):
        hand, foot, ofoot = rel[:, sk.joint(f"{side}Hand")], rel[:, sk.joint(f"{side}Foot")], rel[:, sk.joint(f"{other}Foot")]
        assert np.ptp(hand) > 0.15
        assert np.corrcoef(hand, foot)[0, 1] < -0.8
        assert np.corrcoef(hand, ofoot)[0, 1] > 0.8


def test_dog_walk_is_four_beat_lh_lf_rh_rf(bvh):
    m = bvh["dog"]
    sk = m.skeleton
    wr, wp = motion_fk(m)
    ends = end_site_positions(sk, wr, wp)
    N = int(round(DOG_PERIOD * m.fps))
    land = {}
    for key, leg in DOG_LEGS.items():
        h = ends[:, _end(sk, leg.ball), 1]
        starts = [a for a, b in _runs(h < 0.003) if a > 0]
        land[key] = (starts[0] % N) / N
    order = sorted(land, key=land.get)
    i = order.index("LH")
    assert order[i:] + order[:i] == ["LH", "LF", "RH", "RF"]
    ph = np.array([land[k] for k in ["LH", "LF", "RH", "RF"]])
    gaps = np.mod(np.diff(np.concatenate([ph, ph[:1] + 1.0])), 1.0)
    assert np.allclose(gaps, 0.25, atol=0.05)
    # tail sways, head bobs
    tail = ends[:, _end(sk, "Tail5"), 0] - wp[:, 0, 0]
    assert np.ptp(tail) > 0.06
    head = wp[:, sk.joint("Head"), 1]
    assert 0.005 < np.ptp(head) < 0.1


@pytest.mark.parametrize("c", ALL)
def test_glb_walk_equals_bvh_walk(bvh, glb, c):
    g, acc = glb[c]["g"], glb[c]["acc"]
    m = bvh[c]
    an = [a for a in g.animations if a.name == CLIP[c]]
    assert len(an) == 1
    an = an[0]
    t = acc(an.samplers[0].input).ravel()
    assert np.allclose(t, m.times, atol=1e-6)
    for ch in an.channels:
        out = acc(an.samplers[ch.sampler].output).astype(np.float64)
        j = ch.target.node
        assert g.nodes[j].name == m.skeleton.names[j]
        if ch.target.path == "rotation":
            assert np.all(qdiff(out[:, [3, 0, 1, 2]], m.local_rot[:, j]) < 1e-5)
        else:
            assert j == 0 and np.allclose(out, m.root_pos, atol=1e-5)


# ---------------------------------------------------------------- meshes
@pytest.mark.parametrize("c", ALL)
def test_mesh_is_closed_and_sized(glb, c):
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.Trimesh(glb[c]["pos"], glb[c]["tri"], process=False)
    assert tm.is_watertight and tm.is_winding_consistent
    assert tm.volume > 0.0                           # outward-facing (counter-clockwise) triangles
    assert 2000 <= len(glb[c]["tri"]) <= 10000
    col = np.array(glb[c]["color"])
    if c == "dog":
        assert col[0] > col[1] > col[2]              # warm brown/tan
    else:
        assert col[2] > col[0] and np.ptp(col[:3]) < 0.25   # blue-grey


def _bone_distances(sk, pts):
    """Distance of each point to each joint's bone segments (to children and end sites): (V, J)."""
    wr, wp = sk.rest_world()
    ends = sk.rest_end_positions()
    D = np.full((len(pts), sk.num_joints), np.inf)
    for j in range(sk.num_joints):
        tips = [wp[k] for k in sk.children(j)] + [ends[e] for e in np.nonzero(sk.end_parents == j)[0]]
        for tip in tips or [wp[j]]:
            ab = tip - wp[j]
            t = np.clip((pts - wp[j]) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
            D[:, j] = np.minimum(D[:, j], np.linalg.norm(pts - (wp[j] + t[:, None] * ab), axis=1))
    return D


@pytest.mark.parametrize("c", ALL)
def test_skin_weights(bvh, glb, c):
    sk = bvh[c].skeleton
    G = glb[c]
    w, j, pos = G["weights"], G["joints"], G["pos"]
    V = len(pos)
    assert not G["has_second_set"] and w.shape == (V, 4)          # at most 4 influences
    assert np.all(w >= 0.0) and np.allclose(w.sum(1), 1.0, atol=1e-6)
    assert j.max() < sk.num_joints
    # Mostly weighted to a nearby bone.
    D = _bone_distances(sk, pos)
    dom = j[np.arange(V), np.argmax(w, axis=1)]
    d_dom = D[np.arange(V), dom]
    assert d_dom.max() < 0.25
    assert np.median(d_dom - D.min(1)) < 0.005
    # Smooth across joints: no edge jumps from one bone to another.
    W = np.zeros((V, sk.num_joints))
    np.add.at(W, (np.repeat(np.arange(V), 4), j.ravel()), w.ravel())
    e = np.concatenate([G["tri"][:, [0, 1]], G["tri"][:, [1, 2]], G["tri"][:, [2, 0]]])
    assert np.abs(W[e[:, 0]] - W[e[:, 1]]).max() < 0.5
    assert (np.count_nonzero(W, axis=1) >= 2).mean() > 0.5       # blended, not rigid parts


@pytest.mark.parametrize("c", CHARS)
def test_mesh_skinned_at_bind_pose_is_unchanged_and_walk_keeps_it_on_the_ground(bvh, glb, c):
    from morphplayer.core.skinning import skin_points
    m = bvh[c]
    sk = m.skeleton
    G = glb[c]
    wr, wp = sk.rest_world()
    mats = world_matrices(wr, wp) @ G["ib"]
    out = skin_points(G["pos"], G["joints"], G["weights"], mats)
    assert np.abs(out - G["pos"]).max() < 1e-5 * np.ptp(G["pos"], axis=0).max()
    frames = np.arange(0, m.num_frames, 7)
    wr, wp = fk(sk, m.local_rot[frames], m.root_pos[frames])
    pts = skin_points(G["pos"], G["joints"], G["weights"], world_matrices(wr, wp) @ G["ib"])
    low = pts[..., 1].min(axis=1)
    assert np.all(low > -0.03) and np.all(low < 0.015)     # soles on the ground, nothing sinks


# -------------------------------------------------------- map and scene
def test_map_pairs_are_valid(bvh):
    doc = json.loads((A / "dog_to_human.map.json").read_text())
    assert doc["source"] == "dog.bvh" and doc["target"] == "human.bvh"
    src, tgt = bvh["dog"].skeleton, bvh["human"].skeleton
    pairs = [tuple(p) for p in doc["pairs"]]
    assert all(a in src.index and b in tgt.index for a, b in pairs)
    assert len({a for a, _ in pairs}) == len(pairs)              # no one-to-many
    ia = [src.joint(a) for a, _ in pairs]
    ib = [tgt.joint(b) for _, b in pairs]
    for x in range(len(pairs)):
        for y in range(len(pairs)):
            if src.is_ancestor(ia[x], ia[y]):
                assert not tgt.is_ancestor(ib[y], ib[x]), f"crossed ancestry: {pairs[x]} / {pairs[y]}"
    d = dict(pairs)
    assert d["Hips"] == "Hips" and d["Head"] == "Head" and d["Neck"] == "Neck"
    assert d["HindLeftUpper"] == "LeftUpLeg" and d["HindRightLower"] == "RightLeg"
    assert d["FrontLeftUpper"] == "LeftArm" and d["FrontRightLower"] == "RightForeArm"
    assert not any(a.startswith("Tail") for a in d)
    assert not {"LThumb", "RThumb", "LeftHandIndex1", "RightHandIndex1"} & set(d.values())


def test_map_passes_the_project_validator(bvh):
    mapfile = pytest.importorskip("morphplayer.io.mapfile")
    corr = pytest.importorskip("morphplayer.core.correspondence")
    m = mapfile.read_mapfile(A / "dog_to_human.map.json")
    bound = corr.bind_mapping(m, bvh["dog"].skeleton, bvh["human"].skeleton)
    assert bound.num_pairs == len(m.pairs)
    assert set(bound.named_pairs()) == set(m.pairs)
    # ...and it builds the meta-skeleton the demo morphs through.
    from morphplayer.core.meta_skeleton import build_meta_skeleton, morph_alignment
    meta = build_meta_skeleton(morph_alignment(bound))
    assert meta.num_joints == 31 + 31 - len(m.pairs)


def test_demo_scene_file():
    doc = json.loads((A / "demo.scene.json").read_text())
    assert doc == {"version": 1, "a": {"motion": "dog.glb#Walk", "mesh": "dog.glb"},
                   "b": {"motion": "human.glb#Walk", "mesh": "human.glb"}, "map": "dog_to_human.map.json",
                   "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep"},
                   "camera": {"follow": True}}
    for rel in (doc["a"]["mesh"], doc["b"]["mesh"], doc["map"]):
        assert (A / rel).is_file()


def test_assets_total_under_5_mb():
    assert all((A / f).is_file() for f in FILES)
    total = sum(p.stat().st_size for p in A.rglob("*") if p.is_file())
    assert total < 5 * 1024 * 1024


def test_rebuild_reproduces_identical_bytes(tmp_path):
    pytest.importorskip("skimage", reason="building the assets needs scikit-image")
    pytest.importorskip("fast_simplification", reason="building the assets needs fast-simplification")
    from morphplayer.assetgen.build import build_all
    written = build_all(tmp_path)
    assert sorted(written) == sorted(FILES)
    for name, path in written.items():
        assert Path(path).read_bytes() == (A / name).read_bytes(), f"{name} differs from the committed file"
