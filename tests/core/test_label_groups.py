"""One-to-many suggestion inside one body segment (core/label_groups.py, issue 10):
a source joint on the target's several joints of one segment, on real files."""
import warnings
from functools import lru_cache

import numpy as np
import pytest

from morphplayer.core.body_labels import label_body
from morphplayer.core.correspondence import Mapping, bind_mapping
from morphplayer.core.fk import motion_fk
from morphplayer.core.label_groups import group_violations
from morphplayer.core.label_match import match_labels
from morphplayer.core.retarget import retarget
from morphplayer.core.suggest import SuggestedPair
from tests.conftest import data_file
from tests.core.test_suggest import assert_valid


@lru_cache(maxsize=None)
def _load(rel):
    from morphplayer.io.load import load_motion
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_motion(data_file(rel))
    return m, label_body(m.skeleton, m)


def _maps(src_rel, tgt_rel, for_morph=False):
    (sm, sl), (tm, tl) = _load(src_rel), _load(tgt_rel)
    one = [(a, b) for a, b, _, _ in match_labels(sl, tl, for_morph, one_to_many=False)]
    many = [(a, b) for a, b, _, _ in match_labels(sl, tl, for_morph)]
    return sm, tm, sl, tl, one, many


def _qangle(q1, q2):
    """Angle (degrees) between unit quaternions, by atan2: arccos near 1 is
    quantised at ~1.7e-6 degrees, above the 1e-6 bounds below."""
    from morphplayer.core.quat import qconj, qmul
    d = qmul(qconj(q1), q2)
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0])))


# ------------------------------------------------------------------ the rule, by hand
def test_group_violations_allow_a_group_and_catch_a_bad_hang():
    # source: 0 -> 1 (neck) -> 2 (head); target: 0 -> 1 -> 2 -> 3 (neck01, neck02, head)
    ps = np.array([-1, 0, 1])
    pt = np.array([-1, 0, 1, 2])
    ok = [(0, 0), (1, 1), (1, 2), (2, 3)]  # the head hangs from neck02, driven by the neck: fine
    assert group_violations(ok, ps, pt) == []
    bad = [(0, 0), (1, 1), (0, 2), (2, 3)]  # neck02 on the root's source: the head hangs from the root's group
    assert set(group_violations(bad, ps, pt)) == {(0, 2), (2, 3)}
    assert (2, 3) not in group_violations(bad, ps, pt, loose=frozenset({("t", 3)}))  # an IK effector is exempt


# ------------------------------------------------------------------ real pairs
def test_a_three_joint_neck_and_metatarsals_from_one_joint_each():
    """CMU (two neck joints, a foot) onto MakeHuman (neck01..03, five
    metatarsals a foot): every added pair's two joints share a label, by our
    labels and by the corpus' own, and its target was unpaired."""
    import json
    sm, tm, sl, tl, one, many = _maps("bvh/02_01.bvh", "corpus/files/makehuman_default_tpose.bvh")
    S, T = sm.skeleton, tm.skeleton
    extra = [p for p in many if p not in one]
    assert set(one) <= set(many)
    got = {T.names[b]: S.names[a] for a, b in extra}
    truth = json.loads(data_file("corpus/labels/makehuman_default_tpose.json").read_text())["labels"]
    # The first neck joints pair (both start the neck), the second ones by place, and neck03 joins Neck1.
    assert [(S.names[a], T.names[b]) for a, b in one if T.names[b].startswith("neck")] == \
        [("Neck", "neck01"), ("Neck1", "neck02")]
    assert got["neck03"] == "Neck1"
    assert {f"metatarsal{k}.{s}" for k in range(1, 6) for s in "LR"} <= set(got)
    assert got["metatarsal3.L"] == "LeftFoot" and got["metatarsal3.R"] == "RightFoot"
    one_t = {b for _, b in one}
    for a, b in extra:
        assert b not in one_t
        assert sl.full(a) == tl.full(b), (S.names[a], T.names[b])
        # the corpus labels agree too (spine class as one, as score_labels reads it)
        lab = truth[T.names[b]]
        assert tl.full(b) == lab or (tl.label[b] == "spine" and lab in ("spine_lower", "spine", "chest"))
    bound = bind_mapping(Mapping([(S.names[a], T.names[b]) for a, b in many]), S, T)
    assert bound.one_to_many and bound.kind(T.index["neck02"]) == "one-to-many"
    assert_valid([SuggestedPair(S.names[a], T.names[b], 0.6, "x") for a, b in many], S, T)


def test_a_hand_drives_the_palm_bones_of_a_fan():
    """CMU's one hand joint a side onto a mech whose forearm fans into four
    palm bones (no wrist joint) and onto MakeHuman's four metacarpals under
    its wrist: every palm bone is paired, with that side's hand; in the
    retargeted mech the palm bones the groups added turn as one piece (the
    same world rotation change in every frame; the one-to-one palm bone
    aims at its paired finger, the composite bone's rule)."""
    from morphplayer.core.quat import qconj, qmul
    for tgt, palms in (("quaternius_mech_stan.glb", ["PalmP", "PalmR", "PalmI", "PalmT"]),
                       ("makehuman_default_tpose.bvh", [f"metacarpal{k}" for k in range(1, 5)])):
        sm, tm, sl, tl, one, many = _maps("bvh/02_01.bvh", "corpus/files/" + tgt)
        S, T = sm.skeleton, tm.skeleton
        got = {T.names[b]: S.names[a] for a, b in many}
        for side, hand in (("L", "LeftHand"), ("R", "RightHand")):
            assert [got.get(f"{p}.{side}") for p in palms] == [hand] * 4, (tgt, side)
    T, one, many, motions, ((_, _), (w, _)) = _retarget_both("bvh/02_01.bvh", "corpus/files/quaternius_mech_stan.glb")
    one_t = {b for _, b in one}
    fan = [T.index[f"{p}.L"] for p in ("PalmP", "PalmR", "PalmI", "PalmT") if T.index[f"{p}.L"] not in one_t]
    assert len(fan) == 3
    change = qmul(w[:, fan], qconj(w[:1, fan]))  # world rotation since frame 0, (F, 3, 4)
    assert _qangle(change[:, 0], change[:, 1]).max() < 1e-6 and _qangle(change[:, 0], change[:, 2]).max() < 1e-6
    assert _qangle(change[:, 0], change[:1, 0]).max() > 5.0  # the hand does move


def test_the_morph_still_builds_and_the_groups_stay_in_for_morph():
    from morphplayer.core.meta_skeleton import meta_conflict
    sm, tm, sl, tl, one, many = _maps("bvh/02_01.bvh", "corpus/files/quaternius_horse.glb", for_morph=True)
    S, T = sm.skeleton, tm.skeleton
    assert meta_conflict(S, T, many) is None
    assert meta_conflict(T, S, [(b, a) for a, b in many]) is None
    assert len(many) > len(one)  # groups the meta-skeleton holds stay (the spine's Torso3 here)


def _retarget_both(src_rel, tgt_rel):
    sm, tm, sl, tl, one, many = _maps(src_rel, tgt_rel)
    S, T = sm.skeleton, tm.skeleton
    motions = [retarget(sm, T, bind_mapping(Mapping([(S.names[a], T.names[b]) for a, b in pairs]), S, T))
               for pairs in (one, many)]
    return T, one, many, motions, [motion_fk(m) for m in motions]


def test_retarget_the_pairs_keep_their_rotations_and_places():
    """The pairs the one-to-one map had keep their world rotations (the
    alignment of a joint after a group member inherits its frame: measured
    0.08 deg on this pair) and places (1.1% of the figure's size at the head:
    the horse's neck now turns with the man's neck joint along its length
    instead of bending as one composite bone)."""
    T, one, many, motions, ((w1, p1), (w2, p2)) = _retarget_both("bvh/02_01.bvh", "corpus/files/quaternius_horse.glb")
    paired = sorted({b for _, b in one})
    assert _qangle(w1[:, paired], w2[:, paired]).max() < 0.5
    size = float(np.ptp(p1[0], axis=0).max())
    assert np.linalg.norm(p1[:, paired] - p2[:, paired], axis=-1).max() < 0.03 * size


def test_retarget_a_group_member_turns_with_its_source():
    """A group member follows its source's world rotation, as the joint
    before it in the group does: with no paired joint below it (no composite
    bone to aim) its local rotation is the aligned rest's in every frame
    (MakeHuman's metatarsals on a CMU foot)."""
    T, one, many, motions, _ = _retarget_both("bvh/02_01.bvh", "corpus/files/makehuman_default_tpose.bvh")
    group_of = {b: a for a, b in many}
    paired = set(group_of)
    lr = motions[1].local_rot
    checked = 0
    for a, b in many:
        if (a, b) in one or group_of.get(int(T.parents[b])) != a:
            continue
        below = np.nonzero(T.ancestors()[b])[0]
        if paired & set(below.tolist()):
            continue
        assert _qangle(lr[:, b], lr[:1, b]).max() < 1e-4, T.names[b]
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("src_rel, tgt_rel", [
    ("corpus/files/bvhtoolbox_walk01.bvh", "corpus/files/makehuman_default_tpose.bvh"),
    ("corpus/files/quaternius_knight.glb", "corpus/files/secondlife_bento_tower.bvh"),
    ("corpus/files/kaykit_rig_medium.glb", "corpus/files/quaternius_horse.glb"),
])
def test_maps_with_groups_are_valid(src_rel, tgt_rel):
    for for_morph in (False, True):
        sm, tm, sl, tl, one, many = _maps(src_rel, tgt_rel, for_morph)
        S, T = sm.skeleton, tm.skeleton
        assert set(one) <= set(many)
        # nesting, written independently in test_suggest (IK effectors exempt there via the labels' own list)
        loose = frozenset([("s", j) for j in sl.effectors] + [("t", j) for j in tl.effectors])
        assert set(group_violations(many, S.parents, T.parents, loose)) <= \
            set(group_violations(one, S.parents, T.parents, loose))
        if for_morph:
            from morphplayer.core.meta_skeleton import meta_conflict
            assert meta_conflict(S, T, many) is None and meta_conflict(T, S, [(b, a) for a, b in many]) is None
