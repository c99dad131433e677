"""Anatomical labels and the suggestion built on them, on real files from the wild.

The corpus (``$MORPHPLAYER_TEST_DATA/corpus``: 22 real skeletons in many
conventions and species, labelled joint by joint) is the measure: every
ordered pair suggested and scored with ``shared/tools/score_labels.py``'s
rule, pooled by kind (the figures of BENCHMARKS.md, benchmarks/bench_corpus.py).
The thresholds sit a little under what is measured so that a regression of a
few pairs fails; the targets of issue 10 (0.95 / 0.85 on files never seen)
are what the method aims at, not what these tests can prove.
"""
import importlib.util
import json
import warnings
from functools import lru_cache

import numpy as np
import pytest

from morphplayer.core.body_labels import label_body
from morphplayer.core.label_match import match_labels
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.suggest import suggest_mapping
from tests.conftest import DATA, data_file


def _scorer():
    path = DATA.parent / "tools" / "score_labels.py"
    if not path.exists():
        pytest.skip(f"{path} not found (the corpus scorer, beside the shared data)")
    spec = importlib.util.spec_from_file_location("score_labels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@lru_cache(maxsize=None)
def _corpus():
    """``[(name, labels doc, motion, BodyLabels)]`` of every corpus file."""
    from morphplayer.io.load import load_motion
    labels = data_file("corpus/labels")
    out = []
    for lf in sorted(labels.glob("*.json")):
        doc = json.loads(lf.read_text())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the wasp's repaired weights, the robot's scale
            m = load_motion(DATA / "corpus" / doc["file"])
        out.append((lf.stem, doc, m, label_body(m.skeleton, m)))
    return out


def _pool(ks, kt):
    pair = tuple(sorted((ks, kt)))
    return "-".join(pair) if pair in (("biped", "biped"), ("biped", "quadruped"),
                                      ("quadruped", "quadruped")) else "other"


@lru_cache(maxsize=None)
def _corpus_pairs():
    """Every ordered pair's suggestion: ``{(source, target): [(s name, t name), ...]}``."""
    out = {}
    for sname, _, sm, sl in _corpus():
        for tname, _, tm, tl in _corpus():
            if sname != tname:
                out[(sname, tname)] = [(sm.skeleton.names[a], tm.skeleton.names[b])
                                       for a, b, _, _ in match_labels(sl, tl)]
    return out


# ------------------------------------------------------------ the measure
# Measured (BENCHMARKS.md, issue 10): biped-biped 0.967 / 0.863 one-to-one
# (its ceiling is 0.887: a horse's three neck joints need one source joint
# each), 0.964 / 0.916 with the one-to-many groups (core/label_groups.py),
# 0.992 / 0.990 with hands, necks, heads and clavicles read from geometry;
# biped-quadruped 0.980 / 0.880, 0.980 / 0.907, now 1.000 / 0.962;
# quadruped-quadruped 0.943 / 0.907, now 0.978 / 0.907.
POOLS = {"biped-biped": (0.98, 0.98), "biped-quadruped": (0.98, 0.95), "quadruped-quadruped": (0.95, 0.89)}


def test_corpus_pools_by_kind():
    sc = _scorer()
    docs = {name: doc for name, doc, _, _ in _corpus()}
    tot = {}
    for (s, t), pairs in _corpus_pairs().items():
        S, T = docs[s], docs[t]
        ls, lt = S["labels"], T["labels"]
        good = [p for p in pairs if p[0] in ls and p[1] in lt and sc.same(ls[p[0]], lt[p[1]], T["kind"])]
        have = set(ls.values())
        need = [j for j, lab in lt.items() if lab in sc.CORE and lab in have]
        hit = {b for _, b in good}
        acc = tot.setdefault(_pool(S["kind"], T["kind"]), [0, 0, 0, 0])
        acc[0] += len(good)
        acc[1] += len(pairs)
        acc[2] += sum(j in hit for j in need)
        acc[3] += len(need)
    assert set(POOLS) <= set(tot)
    for kind, (p_min, r_min) in POOLS.items():
        right, n, reached, required = tot[kind]
        assert right / n >= p_min and reached / required >= r_min, (kind, right, n, reached, required)


def test_labels_on_game_rigs_with_ik_feet_and_poles():
    """Quaternius' knight: feet under their own IK root, knee poles in front;
    its labels are those of the corpus file joint for joint."""
    by = {name: (doc, bl) for name, doc, _, bl in _corpus()}
    doc, bl = by["quaternius_knight"]
    spine = {"spine_lower": "spine", "chest": "spine"}  # one class for the scorer
    want = {n: spine.get(lab, lab) for n, lab in doc["labels"].items()}
    assert bl.as_dict() == want
    assert sorted(bl.skeleton.names[j] for j in bl.effectors) == ["Foot.L", "Foot.R"]


def _flip_side_names(n: str) -> str:
    """``LeftArm`` <-> ``RightArm``, ``thigh.L`` <-> ``thigh.R``, Daz's ``lShin`` <-> ``rShin``."""
    for a, b in (("Left", "\0"), ("Right", "Left"), ("\0", "Right"), (".L", "\1"), (".R", ".L"), ("\1", ".R")):
        n = n.replace(a, b)
    if n[:1] in ("l", "r") and n[1:2].isupper():
        n = {"l": "r", "r": "l"}[n[0]] + n[1:]
    return n


def test_sides_come_from_geometry_not_names():
    """A file whose "Left" joints are on the figure's right gets the labels of
    the file named right (the corpus frog's "FrontLeg.L.001" is at -X)."""
    by = {name: m for name, _, m, _ in _corpus()}
    for name in ("cmu_dazfriendly_03_03", "quaternius_horse", "quaternius_knight"):
        sk = by[name].skeleton
        names = [_flip_side_names(n) for n in sk.names]
        assert names != list(sk.names)
        lied = Skeleton(names, sk.parents, sk.offsets, sk.rest_rot, sk.end_parents, sk.end_offsets)
        want = {_flip_side_names(n): lab for n, lab in label_body(sk).as_dict().items()}
        assert label_body(lied).as_dict() == want, name


def test_every_sided_pair_has_its_mirror():
    """Symmetric by construction: a left pair implies the right one."""
    docs = {name: doc for name, doc, _, _ in _corpus()}
    for (s, t), pairs in _corpus_pairs().items():
        ls, lt = docs[s]["labels"], docs[t]["labels"]
        if docs[s]["kind"] not in ("biped", "quadruped") or docs[t]["kind"] not in ("biped", "quadruped"):
            continue
        seen = {}
        for a, b in pairs:
            la, lb = ls.get(a, ""), lt.get(b, "")
            if la[:2] in ("L_", "R_") and la == lb:
                seen.setdefault(la[2:], set()).add(la[:2])
        lopsided = {k for k, v in seen.items() if k not in ("finger", "toe") and v != {"L_", "R_"}}
        assert not lopsided, (s, t, lopsided)


def test_a_neck_never_meets_a_tail():
    """The failure class of issue 10: a horse's neck chain paired with a tail
    (among the bipeds and quadrupeds; insects are reported, not held to it)."""
    docs = {name: doc for name, doc, _, _ in _corpus()}
    for (s, t), pairs in _corpus_pairs().items():
        if "other" in (docs[s]["kind"], docs[t]["kind"]):
            continue
        ls, lt = docs[s]["labels"], docs[t]["labels"]
        bad = [(a, b) for a, b in pairs if {ls.get(a), lt.get(b)} == {"neck", "tail"}]
        assert not bad, (s, t, bad)


def test_zup_decimetre_makehuman_stands_up_and_faces_minus_y():
    by = {name: bl for name, _, _, bl in _corpus()}
    st = by["makehuman_mhx_walk1"].structure
    np.testing.assert_allclose(st.up, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(st.forward, [0, -1, 0], atol=1e-12)


def test_a_fish_has_fins_for_arms_and_a_head_in_front():
    by = {name: (doc, bl) for name, doc, _, bl in _corpus()}
    doc, bl = by["quaternius_shark"]
    got = bl.as_dict()
    assert {got["Bone"], got["Bone.001"]} == {"L_upper_arm", "R_upper_arm"}
    assert got["Bone"] == doc["labels"]["Bone"]  # the side from the geometry, as the labels have it
    assert got["Face"] == "head" and got["Tail"] == "tail"


def test_man_onto_knight_pairs_the_ik_feet_with_the_feet():
    man = data_file("bvh/02_01.bvh")
    from morphplayer.io.load import load_motion
    src = load_motion(man)
    knight = {name: m for name, _, m, _ in _corpus()}["quaternius_knight"]
    pairs = {p.source: p.target for p in suggest_mapping(src.skeleton, knight.skeleton, source_motion=src,
                                                         target_motion=knight)}
    assert pairs["LeftFoot"] == "Foot.L" and pairs["RightFoot"] == "Foot.R"
    assert pairs["LeftLeg"] == "LowerLeg.L" and pairs["RightUpLeg"] == "UpperLeg.R"
    assert "PoleTarget.L" not in pairs.values()


def test_maps_are_symmetric_and_the_morph_builds_them_both_ways():
    """Every ordered corpus pair: the map of B onto A is the inverse of A onto
    B, and a --for-morph map builds the meta-skeleton both ways (the player
    morphs A into B and back with one map), also when a confidence floor
    leaves pairs out (the floor applies before the repairs); the one-to-one
    core is symmetric, the one-to-many groups are added to it each way."""
    from morphplayer.core.meta_skeleton import meta_conflict
    corpus = _corpus()
    for sname, _, sm, sl in corpus:
        for tname, _, tm, tl in corpus:
            if sname >= tname:
                continue
            S, T = sm.skeleton, tm.skeleton
            for for_morph in (False, True):
                there = {(a, b) for a, b, _, _ in match_labels(sl, tl, for_morph, one_to_many=False)}
                back = {(b, a) for a, b, _, _ in match_labels(tl, sl, for_morph, one_to_many=False)}
                assert there == back, (sname, tname, for_morph)
                # The one-to-many groups only add pairs onto joints the map leaves out.
                groups = {(a, b) for a, b, _, _ in match_labels(sl, tl, for_morph)}
                assert there <= groups and not {b for _, b in groups - there} & {b for _, b in there}
            for floor in (0.0, 0.8):
                pairs = [(a, b) for a, b, _, _ in match_labels(sl, tl, True, floor)]
                if pairs:
                    assert meta_conflict(S, T, pairs) is None, (sname, tname, floor)
                    assert meta_conflict(T, S, [(b, a) for a, b in pairs]) is None, (sname, tname, floor)


def test_a_two_bone_arm_with_a_helper_and_zero_length_bones():
    """An arm of an upper arm and a forearm only, with a small helper at the
    elbow and no hand (a review found it crashed): labels without a hand."""
    names = ["hips", "lthigh", "lshin", "rthigh", "rshin", "chest", "luarm", "lfarm", "lhelp", "ruarm", "rfarm",
             "rhelp", "head"]
    par = [-1, 0, 1, 0, 3, 0, 5, 6, 7, 5, 9, 10, 5]
    off = [[0, 10, 0], [1, 0, 0], [0, -5, 0], [-1, 0, 0], [0, -5, 0], [0, 3, 0], [1, 0, 0], [3, 0, 0],
           [.2, .1, 0], [-1, 0, 0], [-3, 0, 0], [-.2, .1, 0], [0, 2, 0]]
    s = Skeleton(names, par, off, None, [7, 10, 2, 4, 12], [[3, 0, 0], [-3, 0, 0], [0, -5, 0], [0, -5, 0], [0, 1, 0]])
    lab = label_body(s).as_dict()
    assert (lab["luarm"], lab["lfarm"], lab["lthigh"], lab["lshin"]) == ("L_upper_arm", "L_forearm", "L_thigh",
                                                                        "L_shin")
    assert (lab["ruarm"], lab["rfarm"]) == ("R_upper_arm", "R_forearm") and lab["hips"] == "pelvis"
    pairs = suggest_mapping(s, s)
    assert [(p.source, p.target) for p in pairs] == [(n, n) for n in names if n not in ("lhelp", "rhelp")] or \
        all(p.source == p.target for p in pairs)
