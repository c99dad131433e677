"""Automatic bone-correspondence suggestion against hand-written reference maps.

The cases (tests/core/suggest_cases.py) are CMU skeletons against other CMU
subjects and against CMU skeletons rebuilt in other conventions (Mixamo,
Unreal, 3ds Max Biped, Blender Rigify, Kinect, Daz Genesis, names that say
nothing; joints removed, added, rotated, rescaled, rest frames randomised, an
asymmetric pose) and human <-> quadruped (Fox.glb, map written by hand).
Every suggestion must be a valid mapping (one-to-one, no crossed ancestry).
The real-file measure, every ordered pair of the labelled corpus, is in
tests/core/test_body_labels.py and benchmarks/bench_corpus.py.
"""
import numpy as np
import pytest

from morphplayer.core.body_labels import label_body
from morphplayer.core.naming import name_similarity, parse_names, tokenize
from morphplayer.core.skeleton import Skeleton, rotate_rest_frames
from morphplayer.core.suggest import suggest_mapping, suggestion_json
from morphplayer.core.quat import qnormalize
from tests.conftest import data_file
from tests.core.suggest_cases import CASES, build_case, edit_skeleton, evaluate, load_side, load_spec

# Per case and pooled, at what is measured (BENCHMARKS.md), so a regression of
# one pair fails: within a species and human <-> quadruped every pair right;
# conventions never seen while writing the code ("unseen", "held out") >= 0.90
# each and >= 0.97 pooled (measured 0.913 worst; pooled precision 0.997,
# recall 0.973: Kinect's thumbs and 3ds Max's Spine/Neck are the misses).
TARGET = {"within": 1.0, "unseen": 0.90, "cross": 1.0}
POOLED = {"within": 1.0, "unseen": 0.97, "cross": 1.0}


def assert_valid(pairs, src: Skeleton, tgt: Skeleton):
    """No joint pair twice, no many-to-many, no crossed ancestry, and every
    pair hanging from the same pair on both sides (its nearest paired
    ancestor), as the meta-skeleton needs; written here independently of the
    code under test.  One-to-many groups (a source joint on the target's
    several neck joints, :mod:`.label_groups`) are allowed: a target joint
    then hangs from a joint its own source drives, or from the pair its
    source hangs from.  Suggestion makes no many-to-one pairs here but legs
    onto a tail (issue 11), which these skeletons do not have."""
    si = [src.index[p.source] for p in pairs]
    ti = [tgt.index[p.target] for p in pairs]
    assert len(set(ti)) == len(ti), "a target joint is driven twice (many-to-one)"
    assert len(set(zip(si, ti))) == len(si), "a pair twice"
    A, B = src.ancestors(), tgt.ancestors()
    for a, ma in zip(si, ti):
        for b, mb in zip(si, ti):
            assert not (A[a, b] and B[mb, ma]), f"crossed ancestry: {src.names[a]} / {src.names[b]}"
    t2s = dict(zip(ti, si))
    src_paired = set(si)

    def anchor(skel, j, paired):
        p = skel.parents[j]
        while p >= 0 and p not in paired:
            p = skel.parents[p]
        return p

    for a, b in zip(si, ti):
        pa, pb = anchor(src, a, src_paired), anchor(tgt, b, t2s)
        assert (pa < 0 and pb < 0) or (pb >= 0 and t2s[pb] in (pa, a)), \
            f"{src.names[a]} -> {tgt.names[b]} hangs from different pairs"
    assert all(0.0 <= p.confidence <= 1.0 and p.reason for p in pairs)


_RUNS = {}


def _run(case):
    """Skeletons, reference and suggestion of a case, computed once per session:
    the one-to-one map (the references are one-to-one) and the default map,
    which adds one-to-many groups (:mod:`.label_groups`)."""
    if case not in _RUNS:
        src, tgt, ref, acc = build_case(case, data_file)
        _RUNS[case] = (src, tgt, ref, acc, suggest_mapping(src, tgt, one_to_many=False), suggest_mapping(src, tgt))
    return _RUNS[case][:5]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_against_reference(case):
    src, tgt, ref, acc, pairs = _run(case)
    assert_valid(pairs, src, tgt)
    ev = evaluate(pairs, ref, acc)
    need = TARGET[case[1]]
    assert ev["precision"] >= need, (ev["wrong"], ev["missing"])
    assert ev["recall"] >= need, (ev["wrong"], ev["missing"])
    assert ev["high_wrong"] == [], ev["high_wrong"]
    # Swapping source and target gives the inverse map (the method is
    # symmetric) where it is one-to-one; the one-to-many groups go from the
    # side with one joint in the segment to the side with several, so each
    # way adds its own, onto target joints the one-to-one map leaves out.
    one = {(p.source, p.target) for p in pairs}
    back = {(p.target, p.source) for p in suggest_mapping(tgt, src, one_to_many=False)}
    assert back == one
    groups = _RUNS[case][5]
    assert_valid(groups, src, tgt)
    assert one <= {(p.source, p.target) for p in groups}
    extra = {(p.source, p.target) for p in groups} - one
    assert not {b for _, b in extra} & {b for _, b in one}
    assert {a for a, _ in extra} <= {a for a, _ in one}


def test_pooled_targets():
    tot = {}
    for case in CASES:
        src, tgt, ref, acc, pairs = _run(case)
        ev = evaluate(pairs, ref, acc)
        t = tot.setdefault(case[1], [0, 0, 0.0, 0])
        t[0] += ev["right"]
        t[1] += ev["suggested"]
        t[2] += ev["recall"] * ev["reference"]
        t[3] += ev["reference"]
    assert set(tot) == set(POOLED)
    for kind, (right, sugg, found, ref) in tot.items():
        assert right / sugg >= POOLED[kind] and found / ref >= POOLED[kind], (kind, right, sugg, found, ref)


def test_evaluate_counts_alternatives_and_errors():
    from morphplayer.core.suggest import SuggestedPair as P
    ref = [("a", "x"), ("b", "y"), ("c", "z")]
    acc = [("d", "y")]  # an alternative for ("b", "y")
    got = [P("a", "x", 0.95, ""), P("d", "y", 0.5, ""), P("c", "w", 0.92, "")]
    ev = evaluate(got, ref, acc)
    assert ev["precision"] == pytest.approx(2 / 3) and ev["recall"] == pytest.approx(2 / 3)
    assert ev["high_wrong"] == [("c", "w")] and ev["missing"] == [("c", "z")]


def test_human_onto_fox_leaves_tail_fingers_and_roots_unmapped():
    src = load_side("bvh/02_01.bvh", data_file)[0]
    fox = load_side("gltf/Fox.glb", data_file)[0]
    pairs = suggest_mapping(src, fox)
    src_used = {p.source for p in pairs}
    tgt_used = {p.target for p in pairs}
    assert not tgt_used & {"b_Tail01_012", "b_Tail02_013", "b_Tail03_014", "_rootJoint", "b_Root_00"}
    assert not src_used & {"LeftFingerBase", "LeftHandIndex1", "LThumb", "RThumb", "LHipJoint", "RHipJoint"}
    m = dict((p.source, p.target) for p in pairs)
    # arms onto front legs, legs onto hind legs, on the same side
    assert m["LeftArm"] == "b_LeftUpperArm_09" and m["RightUpLeg"] == "b_RightLeg01_019"
    # Human <-> quadruped pairs come from structure more than names: none is near-certain
    # where the names disagree (Fox's "Leg01" is a thigh).
    conf = {p.source: p.confidence for p in pairs}
    assert conf["LeftUpLeg"] < 0.8


def test_fox_anatomy_found_from_its_rest_pose():
    fox = load_side("gltf/Fox.glb", data_file)[0]
    bl = label_body(fox)
    lab = bl.as_dict()
    st = bl.structure
    assert fox.names[st.pelvis] == "b_Hip_01"
    assert {lab[n] for n in ("b_Tail01_012", "b_Tail02_013", "b_Tail03_014")} == {"tail"}
    assert lab["b_LeftLeg01_015"] == "L_thigh" and lab["b_RightUpperArm_06"] == "R_upper_arm"
    assert lab["b_LeftFoot02_018"] == "L_toe" and lab["b_RightHand_08"] == "R_hand" and lab["b_Neck_04"] == "neck"
    # The fox walks along +Z with Y up (its head is in front of its tail); a
    # man stands up +Y and CMU's left is +X.
    _, wp = fox.rest_world()
    assert wp[fox.index["b_Head_05"], 2] > wp[fox.index["b_Tail03_014"], 2]
    assert st.forward @ [0, 0, 1] > 0.99 and st.up @ [0, 1, 0] > 0.99
    cmu = label_body(load_side("bvh/02_01.bvh", data_file)[0]).structure
    assert cmu.up @ [0, 1, 0] > 0.99 and cmu.left @ [1, 0, 0] > 0.99


def test_analysis_is_invariant_to_orientation_scale_and_local_frames():
    skel = load_side("bvh/07_01.bvh", data_file)[0]
    rng = np.random.default_rng(4)
    q = qnormalize(rng.normal(size=4))
    rest = skel.rest_rot.copy()
    from morphplayer.core.quat import qmul, quat_to_mat3
    rest[0] = qmul(q, rest[0])
    off = skel.offsets * 37.0
    moved = Skeleton(skel.names, skel.parents, off, rest, skel.end_parents, skel.end_offsets * 37.0)
    moved = rotate_rest_frames(moved, qnormalize(rng.normal(size=(skel.num_joints, 4))))
    a, b = label_body(skel), label_body(moved)
    assert a.as_dict() == b.as_dict()
    np.testing.assert_allclose(a.order, b.order, atol=1e-9)
    # The body frame turns with the rig: the file's axes where it is modelled
    # on them, and where it is turned, up from where its legs hang (a rest
    # pose's legs stand a few degrees off vertical) and forward across it.
    R = quat_to_mat3(q)
    assert np.allclose(a.structure.up, [0, 1, 0]) and np.allclose(a.structure.forward, [0, 0, 1])
    for ua, ub in ((a.structure.up, b.structure.up), (a.structure.forward, b.structure.forward)):
        assert np.degrees(np.arccos(np.clip(ub @ (R @ ua), -1, 1))) < 15.0
    pairs = suggest_mapping(skel, moved)
    assert [(p.source, p.target) for p in pairs] == [(n, n) for n in skel.names]
    assert min(p.confidence for p in pairs) > 0.9


def test_sides_without_names_come_from_geometry():
    skel, origin = load_side("bvh/07_01.bvh|anonymous", data_file)
    lab = label_body(skel).as_dict()
    for cmu, want in (("LeftUpLeg", "L_thigh"), ("LeftHand", "L_hand"), ("RightToeBase", "R_toe"),
                      ("RThumb", "R_finger"), ("Head", "head")):
        assert lab[origin[cmu]] == want, cmu


def test_identity_on_itself_is_complete_and_confident():
    skel = load_side("bvh/cmu_12_01_walk.bvh", data_file)[0]
    pairs = suggest_mapping(skel, skel)
    assert [(p.source, p.target) for p in pairs] == [(n, n) for n in skel.names]
    assert min(p.confidence for p in pairs) > 0.9


def test_variant_builder_keeps_world_positions():
    base = load_side("bvh/07_01.bvh", data_file)[0]
    var, origin = edit_skeleton(base, load_spec("mixamo"))
    _, wb = base.rest_world()
    _, wv = var.rest_world()
    for cmu in ("LeftUpLeg", "Head", "RightHandIndex1", "RThumb"):
        np.testing.assert_allclose(wv[var.index[origin[cmu]]], wb[base.index[cmu]], atol=1e-9)
    assert "LHipJoint" not in origin and var.parents[var.index["mixamorig:LeftUpLeg"]] == 0
    assert var.names[var.parents[var.index["mixamorig:HeadTop_End"]]] == "mixamorig:Head"


# ------------------------------------------------------------ names
def test_tokenize_conventions():
    assert tokenize("mixamorig:LeftUpLeg") == ["left", "up", "leg"]
    assert tokenize("LHipJoint") == ["l", "hip", "joint"]
    assert tokenize("b_Spine01_02") == ["b", "spine", "01", "02"]
    assert tokenize("thigh.L") == ["thigh", "l"]
    assert tokenize("Bip01 L Thigh") == ["bip", "01", "l", "thigh"]
    assert tokenize("upperarm_twist_01_l") == ["upperarm", "twist", "01", "l"]
    assert tokenize("Character1|LeftHand") == ["left", "hand"]


def test_parse_names_sides_concepts_and_decoration():
    fox = parse_names(["_rootJoint", "b_Root_00", "b_Hip_01", "b_Spine01_02", "b_LeftLeg01_015",
                       "b_RightUpperArm_06"])
    assert [(n.side, n.concept) for n in fox] == [(0, "root"), (0, "root"), (0, "pelvis"), (0, "spine"),
                                                 (1, "shin"), (-1, "upperarm")]
    assert fox[4].numbers == (1,)  # the serial "_015" is gone, the chain number stays
    bip = parse_names(["Bip01", "Bip01 Pelvis", "Bip01 L Thigh", "Bip01 R Calf", "Bip01 HeadNub"])
    assert [(n.side, n.concept) for n in bip] == [(0, None), (0, "pelvis"), (1, "thigh"), (-1, "shin"),
                                                 (0, "head")]
    assert bip[4].helper and bip[4].end and not bip[1].helper
    ue = parse_names(["pelvis", "thigh_l", "calf_r", "clavicle_l", "lowerarm_twist_01_l", "ball_r"])
    assert [(n.side, n.concept) for n in ue] == [(0, "pelvis"), (1, "thigh"), (-1, "shin"), (1, "clavicle"),
                                                (1, "forearm"), (-1, "toe")]
    assert ue[4].helper
    rig = parse_names(["upper_arm.L", "shin.R", "f_index.01.L", "DEF-forearm.R"])
    assert [(n.side, n.concept) for n in rig] == [(1, "upperarm"), (-1, "shin"), (1, "finger.index"),
                                                 (-1, "forearm")]


def test_name_similarity():
    a, b, c, d, e, f = parse_names(["LeftUpLeg", "mixamorig:LeftUpLeg", "thigh_l", "calf_l", "Oberschenkel_L",
                                    "LeftToe_End"])
    assert name_similarity(a, b) == 1.0
    assert name_similarity(a, c) == 0.8
    assert name_similarity(a, d) < 0
    assert name_similarity(a, e) is None  # a word we do not know says nothing either way
    assert name_similarity(a, f) < 0  # an end marker is not the bone
    idx, ring, fing, thumb = parse_names(["LeftHandIndex2", "ring_02_l", "Bip01 L Finger1", "thumb_01_l"])
    assert name_similarity(idx, ring) < 0 < name_similarity(idx, fing)  # which finger matters
    assert 0 < name_similarity(thumb, fing) < name_similarity(idx, parse_names(["index_02_l"])[0])


# ------------------------------------------------------------ robustness
def test_odd_skeletons_give_valid_maps():
    rng = np.random.default_rng(1)
    skels = [Skeleton(["a"], [-1], [[0, 0, 0]]),
             Skeleton(["a", "b", "c"], [-1, 0, 1], np.zeros((3, 3))),
             Skeleton(["r", "L", "R"], [-1, 0, 0], [[0, 0, 0], [1, 0, 0], [-1, 0, 0]])]
    for J in (5, 12, 30):
        for _ in range(2):
            par = [-1] + [int(rng.integers(0, j)) for j in range(1, J)]
            skels.append(Skeleton([f"j{k}" for k in range(J)], par, rng.normal(size=(J, 3))))
    for s in skels:
        for t in skels[-4:] + skels[:1]:
            assert_valid(suggest_mapping(s, t), s, t)


def test_suggestion_json_is_the_mapping_file_format():
    skel = load_side("bvh/02_01.bvh", data_file)[0]
    pairs = suggest_mapping(skel, skel)
    d = suggestion_json(pairs, "a.bvh", "b.bvh")
    assert d["source"] == "a.bvh" and d["target"] == "b.bvh"
    assert d["pairs"][0] == ["Hips", "Hips"] and len(d["confidence"]) == len(d["pairs"])
