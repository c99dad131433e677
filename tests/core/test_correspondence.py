"""Correspondence: binding, index arrays, and the refusals (with the pairs named)."""
import numpy as np
import pytest

from morphplayer.core.correspondence import (Mapping, MappingError, ancestor_matrix, bind_mapping,
                                             identity_mapping)
from morphplayer.core.skeleton import Skeleton
from morphplayer.errors import InputError
from tests.conftest import data_file


def chain_skel(names, parents):
    J = len(names)
    off = np.zeros((J, 3))
    off[1:, 1] = 1.0
    return Skeleton(names, parents, off)


# Hips -> {LeftUpLeg -> LeftLeg, RightUpLeg -> RightLeg, Spine -> Chest -> Neck -> Head}
HUMAN = chain_skel(["Hips", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "Spine", "Chest", "Neck", "Head"],
                   [-1, 0, 1, 0, 3, 0, 5, 6, 7])
# Pelvis -> {Tail1 -> Tail2, Back -> Head}
FISH = chain_skel(["Pelvis", "Tail1", "Tail2", "Back", "Head"], [-1, 0, 1, 0, 3])


def test_ancestor_matrix_matches_is_ancestor():
    for skel in (HUMAN, FISH):
        A = ancestor_matrix(skel)
        for a in range(skel.num_joints):
            for b in range(skel.num_joints):
                assert A[a, b] == skel.is_ancestor(a, b)
        # one cached, read-only matrix per skeleton, shared by every caller
        assert skel.ancestors() is A and not A.flags.writeable


def test_identity_bind_index_arrays():
    b = bind_mapping(identity_mapping(HUMAN), HUMAN, HUMAN)
    J = HUMAN.num_joints
    assert b.num_pairs == J and not b.many_to_one
    assert np.array_equal(b.src_idx, np.arange(J)) and np.array_equal(b.tgt_idx, np.arange(J))
    assert np.array_equal(b.tgt_src, np.arange(J)) and np.array_equal(b.src_tgt, np.arange(J))
    assert np.array_equal(b.mapped_tgt, np.arange(J)) and np.array_equal(b.group_start, np.arange(J))
    assert all(b.kind(t) == "one-to-one" for t in range(J))


def test_many_to_one_groups_and_unmapped():
    # Both legs drive the first tail joint, both shins the second (the paper's human -> fish).
    m = Mapping([["Hips", "Pelvis"], ["RightUpLeg", "Tail1"], ["LeftUpLeg", "Tail1"],
                 ["LeftLeg", "Tail2"], ["RightLeg", "Tail2"], ["Spine", "Back"]])
    b = bind_mapping(m, HUMAN, FISH)
    assert b.many_to_one
    assert b.kind(FISH.joint("Tail1")) == "many-to-one" and b.kind(FISH.joint("Head")) == "none"
    assert b.kind(FISH.joint("Back")) == "one-to-one"
    # pairs sorted by target then source; one run per target joint
    assert b.tgt_idx.tolist() == [0, 1, 1, 2, 2, 3]
    assert b.src_idx.tolist() == [0, 1, 3, 2, 4, 5]
    assert b.group_start.tolist() == [0, 1, 3, 5]
    assert b.group_first.tolist() == [0, 1, 1, 3, 3, 5]
    assert b.mapped_tgt.tolist() == [0, 1, 2, 3]
    assert b.tgt_count.tolist() == [1, 2, 2, 1, 0]
    assert sorted(b.sources_of(1).tolist()) == [HUMAN.joint("LeftUpLeg"), HUMAN.joint("RightUpLeg")]
    assert b.src_tgt[HUMAN.joint("Head")] == -1


def _err(m, s=HUMAN, t=HUMAN) -> str:
    with pytest.raises(MappingError) as ei:
        bind_mapping(m, s, t)
    assert isinstance(ei.value, InputError)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def test_empty_map_refused():
    assert "no pairs" in _err(Mapping([]))


def test_unknown_name_suggests_closest_and_names_pair_and_line():
    m = Mapping([["Hips", "Hips"], ["LeftUpLg", "LeftUpLeg"], ["Spine", "Spine"]],
                path="map.json", lines=(3, 4, 5))
    msg = _err(m)
    assert msg.startswith("map.json:4: pair 2 ['LeftUpLg', 'LeftUpLeg']")
    assert "'LeftUpLeg'" in msg and "did you mean" in msg and "source" in msg
    msg = _err(Mapping([["Hips", "Hips"], ["Spine", "Spien"]]))
    assert "pair 2" in msg and "did you mean 'Spine'" in msg and "target" in msg


def test_map_for_other_skeletons():
    m = Mapping([["Pelvis", "Pelvis"], ["Tail1", "Tail1"], ["Back", "Back"]], source="fish.bvh")
    msg = _err(m)
    assert "for other skeletons" in msg and "fish.bvh" in msg and "3 of its 3 source names" in msg


def test_reversed_map_is_recognised():
    m = Mapping([["Hips", "Pelvis"], ["Spine", "Back"], ["Head", "Head"]])
    bind_mapping(m, HUMAN, FISH)
    assert "reversed" in _err(m, FISH, HUMAN)


def test_many_to_many_and_duplicates_refused():
    # one-to-many alone binds (tests/core/test_one_to_many.py); a source joint on
    # two targets, one of which another source drives too, is neither
    msg = _err(Mapping([["Hips", "Hips"], ["Spine", "Spine"], ["Spine", "Chest"], ["Chest", "Chest"]]))
    assert "many-to-many" in msg and "pair 3 ['Spine', 'Chest']" in msg and "pair 2 ['Spine', 'Spine']" in msg \
        and "pair 4 ['Chest', 'Chest']" in msg
    msg = _err(Mapping([["Hips", "Hips"], ["Spine", "Spine"], ["Spine", "Spine"]]))
    assert "repeats" in msg and "pair 3" in msg and "pair 2" in msg


def test_crossed_ancestry_refused_naming_both_pairs():
    # Spine is an ancestor of Neck in the source, but Neck's partner (Spine) is
    # an ancestor of Spine's partner (Neck) in the target.
    m = Mapping([["Hips", "Hips"], ["Spine", "Neck"], ["Neck", "Spine"]], path="m.json", lines=(2, 3, 4))
    msg = _err(m)
    assert "crossed ancestry" in msg and "pair 2 ['Spine', 'Neck']" in msg and "pair 3 ['Neck', 'Spine']" in msg
    assert msg.startswith("m.json:4:")
    # Crossing the root too: a leaf driving the root while the root drives a leaf.
    assert "crossed" in _err(Mapping([["Hips", "Head"], ["Head", "Hips"]]))
    # Not crossed: unrelated in the source, ancestor/descendant in the target.
    bind_mapping(Mapping([["LeftUpLeg", "Spine"], ["RightUpLeg", "Chest"]]), HUMAN, HUMAN)


def test_twist_validation():
    b = bind_mapping(Mapping([["Hips", "Hips"], ["Spine", "Spine"]], twist={"Spine": 90}), HUMAN, HUMAN)
    assert b.twist[HUMAN.joint("Spine")] == pytest.approx(np.pi / 2)
    assert b.twist[HUMAN.joint("Hips")] == 0.0
    assert "in no pair" in _err(Mapping([["Hips", "Hips"]], twist={"Spine": 10}))
    assert "did you mean 'Spine'" in _err(Mapping([["Hips", "Hips"], ["Spine", "Spine"]], twist={"Spime": 10}))


def test_reversed_mapping_roundtrip():
    m = Mapping([["Hips", "Pelvis"], ["Spine", "Back"]], twist={"Back": 5.0}, source="a", target="b")
    r = m.reversed()
    assert r.pairs == (("Pelvis", "Hips"), ("Back", "Spine")) and r.source == "b" and r.twist == {}


def test_cmu_identity_and_cross_subject():
    s = __import__("morphplayer.io.bvh", fromlist=["read_bvh"]).read_bvh(data_file("bvh/02_01.bvh")).skeleton
    t = __import__("morphplayer.io.bvh", fromlist=["read_bvh"]).read_bvh(data_file("bvh/07_01.bvh")).skeleton
    b = bind_mapping(identity_mapping(s, t), s, t)
    assert b.num_pairs == 31 and np.array_equal(b.tgt_src, np.arange(31))


def test_bind_either_way_reads_a_map_written_the_other_way():
    from morphplayer.core.correspondence import bind_either_way
    a = chain_skel(["Hips", "Spine", "Head"], [-1, 0, 1])
    b = chain_skel(["Pelvis", "Back", "Skull"], [-1, 0, 1])
    m = Mapping([["Pelvis", "Hips"], ["Back", "Spine"]], twist={"Spine": 10.0})  # written B -> A
    fwd, side = bind_either_way(m.reversed(), a, b)
    assert side == "source" and fwd.source is a and fwd.mapping.pairs == (("Hips", "Pelvis"), ("Spine", "Back"))
    # a morph: the map as written, B its source, twists kept
    bm, side = bind_either_way(m, a, b, flip="skeletons")
    assert side == "target" and bm.source is b and bm.target is a and bm.mapping is m
    assert bm.twist[a.joint("Spine")] == pytest.approx(np.radians(10.0))
    # retarget: the reversed map from A to B, twists dropped
    br, side = bind_either_way(m, a, b, flip="map")
    assert side == "target" and br.source is a and br.target is b
    assert br.mapping.pairs == (("Hips", "Pelvis"), ("Spine", "Back")) and br.mapping.twist == {}
    # neither way: the error of the map as written
    bad = Mapping([["Hips", "Nope"]])
    with pytest.raises(MappingError) as e:
        bind_either_way(bad, a, b, flip="map")
    assert str(e.value) == _msg(bad, a, b)
    with pytest.raises(ValueError):
        bind_either_way(m, a, b, flip="sideways")


def _msg(m, s, t):
    try:
        bind_mapping(m, s, t)
    except MappingError as e:
        return str(e)
    raise AssertionError("binds")
