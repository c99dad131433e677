"""Meta-skeleton (paper 4.1): structure, many-to-one, ambiguity, rest frames."""
import numpy as np
import pytest

from morphplayer.core.correspondence import Mapping, MappingError, bind_mapping, identity_mapping
from morphplayer.core.fk import fk
from morphplayer.core.meta_skeleton import MetaSkeletonError, bind_for_morph, build_meta_skeleton, morph_alignment
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.quat import qmul
from morphplayer.errors import InputError
from tests.conftest import data_file


def skel(spec):
    """``[(name, parent name or None, offset)]`` -> Skeleton."""
    names = [n for n, _, _ in spec]
    parents = [-1 if p is None else names.index(p) for _, p, _ in spec]
    return Skeleton(names, parents, [o for _, _, o in spec])


def meta_of(A, B, pairs, a_side="source", twist=None):
    bound = bind_mapping(Mapping(tuple(pairs), twist or {}), A, B)
    return build_meta_skeleton(morph_alignment(bound), a_side)


def check_embedding(meta):
    """Each side's hierarchy is the meta hierarchy restricted to that side."""
    for s in range(2):
        sk = meta.side_skeleton(s)
        node = meta.node_of(s)
        assert np.array_equal(meta.joint[s, node], np.arange(sk.num_joints))
        for j in range(sk.num_joints):
            p = meta.parents[node[j]]
            while p >= 0 and meta.joint[s, p] < 0:
                p = meta.parents[p]
            want = node[sk.parents[j]] if sk.parents[j] >= 0 else -1
            assert p == want, (s, sk.names[j])


# ------------------------------------------------------------------ synthetic
HUMAN = skel([("Hips", None, (0, 1, 0)), ("Spine", "Hips", (0, 0.3, 0)), ("Head", "Spine", (0, 0.4, 0)),
              ("LLeg", "Hips", (0.1, -0.5, 0)), ("LFoot", "LLeg", (0, -0.4, 0)),
              ("RLeg", "Hips", (-0.1, -0.5, 0)), ("RFoot", "RLeg", (0, -0.4, 0)),
              ("Finger", "Head", (0, 0.1, 0))])
FISH = skel([("Root", None, (0, 0, 0)), ("Body", "Root", (0, 0, 0.5)), ("Head", "Body", (0, 0, 0.5)),
             ("Tail", "Root", (0, 0, -0.5)), ("Fin", "Tail", (0, 0, -0.3))])


def test_union_structure_and_kinds():
    meta = meta_of(HUMAN, FISH, [("Hips", "Root"), ("Spine", "Body"), ("Head", "Head"), ("LLeg", "Tail")])
    assert meta.num_joints == HUMAN.num_joints + FISH.num_joints - 4
    assert np.all(meta.parents[1:] < np.arange(1, meta.num_joints)) and meta.parents[0] == -1
    kinds = dict(zip(meta.names, meta.kind))
    assert kinds["Hips/Root"] == "pair" and kinds["LLeg/Tail"] == "pair"
    assert kinds["Fin"] == "b" and kinds["Finger"] == "a" and kinds["RLeg"] == "a"
    check_embedding(meta)
    # zero bone on the side where a joint does not exist, the side's own bone where it does
    for m in range(meta.num_joints):
        for s in range(2):
            if meta.joint[s, m] < 0:
                assert meta.length[s, m] == 0.0
    m = meta.names.index("Fin")
    assert meta.length[1, m] == pytest.approx(0.3) and meta.length[0, m] == 0.0
    assert meta.joint_names()[m] == {"name": "Fin", "a": None, "b": "Fin"}


def test_many_to_one_shallowest_is_primary_and_siblings_take_the_first():
    # both legs to the tail: siblings of one depth, the first (LLeg) is primary
    pairs = [("Hips", "Root"), ("LLeg", "Tail"), ("RLeg", "Tail"), ("LFoot", "Fin"), ("RFoot", "Fin")]
    meta = meta_of(HUMAN, FISH, pairs)
    kinds = dict(zip(meta.names, meta.kind))
    assert kinds["LLeg/Tail"] == "pair" and kinds["LFoot/Fin"] == "pair"
    assert kinds["RLeg"] == "a" and kinds["RFoot"] == "a"
    ia, ib = HUMAN.index, FISH.index
    assert set(meta.demoted) == {(ia["RLeg"], ib["Tail"]), (ia["RFoot"], ib["Fin"])}
    # the demoted joints hang from their own A parent and keep no B bone: they shrink away
    r = meta.names.index("RLeg")
    assert meta.names[meta.parents[r]] == "Hips/Root" and meta.length[1, r] == 0.0
    check_embedding(meta)
    # an ancestor and its descendant to one joint: the ancestor (shallower) is primary
    meta = meta_of(HUMAN, FISH, [("Hips", "Root"), ("Spine", "Body"), ("Head", "Body")])
    kinds = dict(zip(meta.names, meta.kind))
    # A's demoted Head and B's unpaired Head would share a name: both get their side's prefix
    assert kinds["Spine/Body"] == "pair" and kinds["A:Head"] == "a" and kinds["B:Head"] == "b"
    check_embedding(meta)


def test_ambiguous_nesting_is_refused_naming_the_pairs():
    # Spine is Head's ancestor in A, but the two are siblings in B
    B = skel([("Hips", None, (0, 1, 0)), ("Spine", "Hips", (0, 0.3, 0)), ("Head", "Hips", (0, 0.7, 0))])
    with pytest.raises(MetaSkeletonError) as e:
        meta_of(HUMAN, B, [("Hips", "Hips"), ("Spine", "Spine"), ("Head", "Head")])
    msg = str(e.value)
    assert isinstance(e.value, InputError)
    assert "['Head', 'Head']" in msg and "['Spine', 'Spine']" in msg and "ambiguous" in msg


def test_unmapped_joints_needed_in_two_orders_are_refused():
    # A: R -> {X, Z -> Y}; B: S -> {X, Y}.  B's unmapped S must sit below A's R for
    # pair X but below A's Z for pair Y: no single meta-skeleton holds both.
    A = skel([("R", None, (0, 0, 0)), ("X", "R", (1, 0, 0)), ("Z", "R", (0, 1, 0)), ("Y", "Z", (0, 1, 0))])
    B = skel([("S", None, (0, 0, 0)), ("X", "S", (1, 0, 0)), ("Y", "S", (0, 2, 0))])
    with pytest.raises(MetaSkeletonError) as e:
        meta_of(A, B, [("X", "X"), ("Y", "Y")])
    assert "['X', 'X']" in str(e.value) and "['Y', 'Y']" in str(e.value)
    # mapping Z too makes it well defined
    B2 = skel([("S", None, (0, 0, 0)), ("X", "S", (1, 0, 0)), ("Z", "S", (0, 1, 0)), ("Y", "Z", (0, 1, 0))])
    check_embedding(meta_of(A, B2, [("X", "X"), ("Y", "Y"), ("Z", "Z")]))


def test_crossed_ancestry_is_refused_before_the_meta_skeleton():
    with pytest.raises(MappingError):
        meta_of(HUMAN, HUMAN, [("Hips", "Hips"), ("Spine", "Head"), ("Head", "Spine")])


def test_rest_frames_agree_on_both_sides():
    """G_A = W_A q_A and G_B = W_B q_B are the same rotation at the aligned rest."""
    meta = meta_of(HUMAN, FISH, [("Hips", "Root"), ("Spine", "Body"), ("Head", "Head"), ("LLeg", "Tail")])
    al = meta.alignment
    for s, rest in ((0, al.src_rest_rot), (1, al.tgt_rest_rot)):
        G = qmul(rest[meta.src[s]], meta.q[s])
        # The chordal distance |G -+ G_rest| (well conditioned at 0: 3e-16 here),
        # not qangle: its arccos reads 5e-8 rad for quaternions equal to the last
        # bit, a floor that moves with the CPU.  1e-12 is a few products of a
        # handful of ulps each, times a margin of 100.
        d = np.minimum(np.linalg.norm(G - meta.rest_world_rot, axis=-1),
                       np.linalg.norm(G + meta.rest_world_rot, axis=-1))
        assert d.max() < 1e-12


def test_bind_for_morph_reads_a_map_either_way():
    m = Mapping((("Hips", "Root"), ("Spine", "Body")))
    b1, side1 = bind_for_morph(m, HUMAN, FISH)
    b2, side2 = bind_for_morph(m, FISH, HUMAN)
    assert (side1, side2) == ("source", "target")
    meta = build_meta_skeleton(morph_alignment(b2), side2)
    assert meta.a is FISH and meta.b is HUMAN
    check_embedding(meta)


# ------------------------------------------------------------------ real skeletons
def load_cmu_fox():
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.mapfile import read_mapfile
    cmu = read_bvh(data_file("bvh/02_01.bvh"))
    fox = read_gltf(data_file("gltf/Fox.glb"))
    return cmu, fox, read_mapfile("tests/data/map_cmu_fox.json")


def test_cmu_and_fox_union_both_ways():
    cmu, fox, mp = load_cmu_fox()
    for A, B in ((cmu.skeleton, fox.skeleton), (fox.skeleton, cmu.skeleton)):
        bound, side = bind_for_morph(mp, A, B)
        meta = build_meta_skeleton(morph_alignment(bound), side)
        check_embedding(meta)
        assert meta.num_joints == A.num_joints + B.num_joints - len(mp.pairs)
        kinds = dict(zip(meta.names, meta.kind))
        tail = [n for n in meta.names if "Tail" in n]
        fingers = [n for n in meta.names if "Finger" in n or "Thumb" in n or "HandIndex" in n]
        assert len(tail) == 3 and len(fingers) == 6
        fox_side = "b" if A is cmu.skeleton else "a"
        assert all(kinds[n] == fox_side for n in tail)
        assert all(kinds[n] == ("a" if fox_side == "b" else "b") for n in fingers)
        assert len(set(meta.names)) == meta.num_joints
        assert meta.joint[0, meta.top] == A.index["Hips" if A is cmu.skeleton else "b_Hip_01"]


def test_meta_rest_pose_at_w0_is_a_rest_pose():
    """The meta Skeleton's own rest (side A's) puts A's joints where A's rest does."""
    cmu, fox, mp = load_cmu_fox()
    bound, side = bind_for_morph(mp, cmu.skeleton, fox.skeleton)
    meta = build_meta_skeleton(morph_alignment(bound), side)
    wr, wp = fk(meta.skeleton, meta.skeleton.rest_rot, meta.skeleton.offsets[0])
    _, pa = cmu.skeleton.rest_world()
    assert np.abs(wp[meta.node_a] - pa).max() < 1e-9 * cmu.skeleton.height()


def test_identity_map_on_one_skeleton_is_that_skeleton():
    from morphplayer.io.bvh import read_bvh
    m = read_bvh(data_file("bvh/02_01.bvh"))
    meta = meta_of(m.skeleton, m.skeleton, identity_mapping(m.skeleton).pairs)
    assert meta.names == m.skeleton.names
    assert np.array_equal(meta.parents, m.skeleton.parents)
    assert set(meta.kind) == {"pair"}
    assert np.allclose(meta.length[0], meta.length[1])
