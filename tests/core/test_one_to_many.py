"""One source joint on several target joints, and several onto one, both ways
(issue 11): binding, map files, retargeting, the meta-skeleton and the morph,
and ``map suggest`` between a legless body (the corpus shark) and a man."""
import json

import numpy as np
import pytest

from morphplayer.core.alignment import align
from morphplayer.core.correspondence import Mapping, MappingError, bind_either_way, bind_mapping
from morphplayer.core.fk import fk, motion_fk
from morphplayer.core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
from morphplayer.core.morph import MorphRig, TransitionPlan, yaw_matrix
from morphplayer.core.morph_pairs import morph_mapping
from morphplayer.core.motion import Motion
from morphplayer.core.quat import qconj, qmul, to_scipy
from morphplayer.core.retarget import build_retargeter, retarget
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.suggest import suggest_mapping
from morphplayer.errors import InputError
from morphplayer.io.mapfile import parse_mapfile, read_mapfile, write_mapfile
from tests.conftest import data_file

LABELS = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "labels"


def _skel(names, parents, offsets):
    return Skeleton(names, parents, np.asarray(offsets, float))


# Hips -> {LeftUpLeg -> LeftLeg, RightUpLeg -> RightLeg, Spine -> Head}, legs down, spine up
MAN = _skel(["Hips", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "Spine", "Head"],
            [-1, 0, 1, 0, 3, 0, 5],
            [[0, 1, 0], [0.1, 0, 0], [0, -0.5, 0], [-0.1, 0, 0], [0, -0.5, 0], [0, 0.3, 0], [0, 0.3, 0]])
# Root -> {Tail1 -> Tail2 (backwards, -Z), Back -> Head (forwards)}
FISH = _skel(["Root", "Tail1", "Tail2", "Back", "Head"], [-1, 0, 1, 0, 3],
             [[0, 0.5, 0], [0, 0, -0.3], [0, 0, -0.3], [0, 0, 0.3], [0, 0, 0.3]])
TAIL_ON_LEGS = [["Root", "Hips"], ["Tail1", "LeftUpLeg"], ["Tail1", "RightUpLeg"], ["Tail2", "LeftLeg"],
                ["Tail2", "RightLeg"], ["Back", "Spine"], ["Head", "Head"]]


def _qdist(a, b):
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def _swim(skel: Skeleton, frames=40, seed=3) -> Motion:
    """A smooth random clip on ``skel`` (every joint turning, the root moving)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, frames)[:, None, None]
    amp, ph = rng.uniform(0.1, 0.6, (1, skel.num_joints, 3)), rng.uniform(0, 6, (1, skel.num_joints, 3))
    rv = amp * np.sin(t + ph)
    from scipy.spatial.transform import Rotation
    q = Rotation.from_rotvec(rv.reshape(-1, 3)).as_quat().reshape(frames, skel.num_joints, 4)[..., [3, 0, 1, 2]]
    lr = qmul(np.broadcast_to(skel.rest_rot, q.shape), q)
    rp = skel.offsets[0] + np.stack([np.sin(t[:, 0, 0]), 0.1 * np.cos(t[:, 0, 0]), t[:, 0, 0]], axis=1) * 0.2
    return Motion(skel, 30.0, lr, rp)


# ------------------------------------------------------------------ binding
def test_one_to_many_binds_with_its_index_arrays():
    b = bind_mapping(Mapping(TAIL_ON_LEGS), FISH, MAN)
    t1, t2 = FISH.joint("Tail1"), FISH.joint("Tail2")
    assert b.one_to_many and not b.many_to_one
    assert b.targets_of(t1).tolist() == [MAN.joint("LeftUpLeg"), MAN.joint("RightUpLeg")]
    assert b.src_count[t1] == 2 and b.src_count[FISH.joint("Head")] == 1
    assert b.src_tgt[t1] == MAN.joint("LeftUpLeg")  # the lowest target joint
    assert b.kind(MAN.joint("RightLeg")) == "one-to-many" and b.kind(MAN.joint("Head")) == "one-to-one"
    assert b.tgt_src[MAN.joint("RightUpLeg")] == t1 and b.num_pairs == len(TAIL_ON_LEGS)


def test_reading_the_map_the_other_way_flips_one_to_many_into_many_to_one():
    m = Mapping(TAIL_ON_LEGS, path="t.json", lines=tuple(range(3, 3 + len(TAIL_ON_LEGS))))
    r = m.reversed()
    assert r.pairs == tuple((b, a) for a, b in m.pairs) and r.lines == m.lines and r.path == "t.json"
    b = bind_mapping(r, MAN, FISH)
    tail1 = FISH.joint("Tail1")
    assert b.many_to_one and not b.one_to_many and b.kind(tail1) == "many-to-one"
    assert sorted(b.sources_of(tail1).tolist()) == [MAN.joint("LeftUpLeg"), MAN.joint("RightUpLeg")]
    # bind_either_way: a retarget from the man reads the map reversed; a morph keeps it as written
    bm, side = bind_either_way(m, MAN, FISH, flip="map")
    assert side == "target" and bm.many_to_one and bm.source is MAN
    bs, side = bind_either_way(m, MAN, FISH, flip="skeletons")
    assert side == "target" and bs.one_to_many and bs.source is FISH


def test_many_to_many_refused_with_file_and_line():
    text = ('{"pairs": [\n  ["Root", "Hips"],\n  ["Tail1", "LeftUpLeg"],\n  ["Tail1", "RightUpLeg"],\n'
            '  ["Tail2", "RightUpLeg"]\n]}\n')
    m = parse_mapfile(text, "bad.json")
    with pytest.raises(MappingError) as ei:
        bind_mapping(m, FISH, MAN)
    msg = str(ei.value)
    assert isinstance(ei.value, InputError) and "\n" not in msg
    assert msg.startswith("bad.json:4:") and "many-to-many" in msg and "['Tail1', 'RightUpLeg']" in msg
    # and the same pair twice stays an error too
    text = '{"pairs": [\n  ["Tail1", "LeftUpLeg"],\n  ["Tail1", "RightUpLeg"],\n  ["Tail1", "LeftUpLeg"]\n]}'
    with pytest.raises(MappingError, match=r"^dup\.json:4: .*repeats pair 1"):
        bind_mapping(parse_mapfile(text, "dup.json"), FISH, MAN)


def test_map_file_round_trip_one_to_many_and_back(tmp_path):
    m = Mapping(TAIL_ON_LEGS, twist={"LeftLeg": 30.0}, source="fish.glb", target="man.bvh",
                confidence=tuple(np.linspace(0.4, 1.0, len(TAIL_ON_LEGS))))
    p = tmp_path / "fish_man.json"
    write_mapfile(p, m)
    r = read_mapfile(p)
    assert r.pairs == m.pairs and r.twist == m.twist and r.confidence == pytest.approx(m.confidence, abs=5e-4)
    assert [json.loads(ln.strip().rstrip(",")) for ln in np.array(p.read_text().splitlines())[np.array(r.lines) - 1]] \
        == [list(x) for x in m.pairs]
    b1, b2 = bind_mapping(m, FISH, MAN), bind_mapping(r, FISH, MAN)
    assert np.array_equal(b1.src_idx, b2.src_idx) and np.array_equal(b1.tgt_idx, b2.tgt_idx)
    q = tmp_path / "man_fish.json"
    write_mapfile(q, r.reversed())
    back = read_mapfile(q)
    assert back.pairs == tuple((b, a) for a, b in m.pairs) and bind_mapping(back, MAN, FISH).many_to_one


# ------------------------------------------------------------------ retargeting
def _changes(bound, src, out):
    """World rotation change from the aligned rest, ``(F, J, 4)`` per side."""
    al = align(bound)
    ws, wt = motion_fk(src)[0], motion_fk(out)[0]
    return qmul(ws, qconj(al.src_rest_rot)), qmul(wt, qconj(al.tgt_rest_rot))


def test_one_tail_joint_drives_both_hips_exactly():
    src = _swim(FISH)
    b = bind_mapping(Mapping(TAIL_ON_LEGS), FISH, MAN)
    out = retarget(src, MAN, b)
    ds, dt = _changes(b, src, out)
    for s, t in zip(b.src_idx.tolist(), b.tgt_idx.tolist()):
        assert _qdist(dt[:, t], ds[:, s]).max() < 1e-9, (FISH.names[s], MAN.names[t])
    lu, ru = MAN.joint("LeftUpLeg"), MAN.joint("RightUpLeg")
    assert _qdist(dt[:, lu], dt[:, ru]).max() < 1e-9
    # each from its own aligned rest: the two legs stay apart
    wp = motion_fk(out)[1]
    assert np.linalg.norm(wp[:, lu] - wp[:, ru], axis=-1).min() > 0.15
    # the direct path (source local rotations through fixed 4x4 maps) takes one-to-many maps
    assert build_retargeter(b, src).direct
    assert np.abs(retarget(src, MAN, b, direct=False).local_rot - out.local_rot).max() < 1e-12


def test_parent_and_child_on_one_source_joint_turn_together():
    # Tail1 drives both the thigh and the shin: the shin keeps its aligned rest local rotation
    pairs = [["Root", "Hips"], ["Tail1", "LeftUpLeg"], ["Tail1", "LeftLeg"], ["Back", "Spine"]]
    b = bind_mapping(Mapping(pairs), FISH, MAN)
    src = _swim(FISH, seed=5)
    out = retarget(src, MAN, b)
    assert np.isfinite(out.local_rot).all()
    ll = MAN.joint("LeftLeg")
    assert _qdist(out.local_rot[:, ll], align(b).target.rest_rot[ll][None]).max() < 1e-9
    g = retarget(src, MAN, b, direct=False)
    assert np.abs(g.local_rot - out.local_rot).max() < 1e-12


def test_legs_onto_one_tail_joint_average_both_ways():
    src = _swim(MAN, seed=7)
    b = bind_mapping(Mapping(TAIL_ON_LEGS).reversed(), MAN, FISH)
    out = retarget(src, FISH, b)
    ds, dt = _changes(b, src, out)
    t1 = FISH.joint("Tail1")
    lu, ru = MAN.joint("LeftUpLeg"), MAN.joint("RightUpLeg")
    mean = np.stack([to_scipy(np.stack([ds[f, lu], ds[f, ru]])).mean().as_quat()[[3, 0, 1, 2]]
                     for f in range(src.num_frames)])  # scipy's chordal mean, independent
    assert _qdist(dt[:, t1], mean).max() < 1e-9


# ------------------------------------------------------------------ the corpus shark and a CMU man
def _shark():
    from morphplayer.io.load import load_motion_and_asset
    return load_motion_and_asset(data_file("corpus/files/quaternius_shark.glb"))[0]


def _man():
    from morphplayer.io.bvh import read_bvh
    return read_bvh(data_file("bvh/02_01.bvh"))


def _labels(rel):
    return json.loads(data_file(rel).read_text())["labels"] if not rel.startswith("own:") else \
        json.loads((LABELS / rel[4:]).read_text())["labels"]


def _suggest(a, b, for_morph=False):
    return Mapping(tuple((p.source, p.target) for p in suggest_mapping(
        a.skeleton, b.skeleton, source_motion=a, target_motion=b, for_morph=for_morph)))


def test_suggest_pairs_the_shark_tail_with_both_legs():
    sh, man = _shark(), _man()
    ls, lm = _labels("corpus/labels/quaternius_shark.json"), _labels("own:cmu_02_01.json")
    m = _suggest(sh, man)
    thighs = [t for t, lab in lm.items() if lab.endswith("_thigh")]
    assert len(thighs) == 2
    drivers = {a for a, b in m.pairs if b in thighs}
    assert len(drivers) == 1 and sum(b in thighs for _, b in m.pairs) == 2  # one joint, both thighs
    (d,) = drivers
    assert ls[d] == "tail" and bind_mapping(m, sh.skeleton, man.skeleton).one_to_many
    # man onto shark: the same pairs read the other way (legs onto the tail)
    r = _suggest(man, sh)
    assert sorted(r.pairs) == sorted((b, a) for a, b in m.pairs)
    assert bind_mapping(r, man.skeleton, sh.skeleton).many_to_one


@pytest.mark.parametrize("for_morph", [False, True])
def test_suggest_never_pairs_fins_with_feet_and_keeps_legs_together(for_morph):
    sh, man = _shark(), _man()
    ls, lm = _labels("corpus/labels/quaternius_shark.json"), _labels("own:cmu_02_01.json")
    for m, (S, T) in ((_suggest(sh, man, for_morph), (ls, lm)), (_suggest(man, sh, for_morph), (lm, ls))):
        for a, b in m.pairs:
            la, lb = S[a].split("_", 1)[-1], T[b].split("_", 1)[-1]
            assert not ({la, lb} & {"upper_arm", "forearm", "hand"} and {la, lb} & {"foot", "toe"}), (a, b)
        legs = [p for p in m.pairs if {S[p[0]], T[p[1]]} & {"L_thigh", "R_thigh"}]
        assert len(legs) in (0, 2)  # both legs or neither (twins are kept and dropped together)
    if for_morph:  # the map builds the morph both ways as it is
        from morphplayer.core.meta_skeleton import meta_conflict
        m = _suggest(sh, man, True)
        S, T = sh.skeleton, man.skeleton
        ix = [(S.index[a], T.index[b]) for a, b in m.pairs]
        assert meta_conflict(S, T, ix) is None and meta_conflict(T, S, [(b, a) for a, b in ix]) is None


def test_shark_on_man_and_man_on_shark_retarget():
    sh, man = _shark(), _man()
    for a, b in ((sh, man), (man, sh)):
        bound = bind_mapping(_suggest(a, b), a.skeleton, b.skeleton)
        out = retarget(a, b.skeleton, bound)
        assert np.isfinite(out.local_rot).all() and np.isfinite(out.root_pos).all()
        assert np.abs(retarget(a, b.skeleton, bound, direct=False).local_rot - out.local_rot).max() < 1e-12
        ds, dt = _changes(bound, a, out)
        one = bound.tgt_count[bound.tgt_idx] == 1
        for s, t in zip(bound.src_idx[one].tolist(), bound.tgt_idx[one].tolist()):
            assert _qdist(dt[:, t], ds[:, s]).max() < 1e-9
    # the man's thighs turn exactly as the shark's tail joint driving them
    bound = bind_mapping(_suggest(sh, man), sh.skeleton, man.skeleton)
    assert bound.one_to_many


def _fit_meta(bound, side):
    """The meta-skeleton as ``transition`` and the player fit a map: leave out
    the pair each refusal blames until it builds (player/session.py)."""
    from morphplayer.core.meta_skeleton import MetaSkeletonError
    from morphplayer.core.morph_pairs import without_pairs
    while True:
        try:
            return bound, build_meta_skeleton(morph_alignment(bound), side)
        except MetaSkeletonError as e:
            cut = next(p for p in e.drop if p in bound.mapping.pairs)
            bound = bind_mapping(without_pairs(bound.mapping, [cut]), bound.source, bound.target)


@pytest.mark.parametrize("shark_first", [True, False])
def test_shark_man_morph_builds_and_plays(shark_first):
    sh, man = _shark(), _man()
    ma, mb = (sh, man) if shark_first else (man, sh)
    m = _suggest(sh, man)  # one map, written shark -> man, serves both ways
    bound, side = bind_for_morph(m, ma.skeleton, mb.skeleton)
    assert side == ("source" if shark_first else "target")
    kept, _ = morph_mapping(bound)
    bound, meta = _fit_meta(bind_mapping(kept, bound.source, bound.target), side)
    assert {b for a, b in bound.mapping.pairs if a == "Tail"} == {"LeftUpLeg", "RightUpLeg"}  # kept
    # the tail pairs with one thigh; the other thigh is the man's own (it grows in / shrinks away)
    assert len(meta.demoted) >= 1
    thighs = [man.skeleton.joint(n) for n in ("LeftUpLeg", "RightUpLeg")]
    man_side = 1 if shark_first else 0
    kinds = {meta.kind[meta.node_of(man_side)[j]] for j in thighs}
    assert kinds == {"pair", "b" if shark_first else "a"}
    loops = (shark_first, not shark_first)
    rig = MorphRig(meta, (ma, mb), loops)
    plan = TransitionPlan(0.5, 0.5, 0.6)
    yaw, shift = rig.realign(plan)
    t = np.arange(int((plan.end + 0.3) * 30)) / 30.0
    ta, tb, w = plan.times(t)
    lr, rp, lp = rig.pose(ta, tb, w)
    P = fk(meta.skeleton, lr, rp, lp)[1]
    assert np.isfinite(P).all()
    out = rig.evaluate(ta[::5], tb[::5], w[::5])
    assert np.isfinite(out.world).all() and np.abs(out.world[..., :3, 3] - P[::5]).max() < 1e-6 * 10
    # before the window A is reproduced, after it B (up to the realignment)
    def side_fk(mo, tt, loop):
        return fk(mo.skeleton, *mo.sample(tt, "loop" if loop else "clamp"))[1]
    before, after = w == 0, w == 1
    ha, hb = ma.skeleton.height(), mb.skeleton.height()
    if not loops[0]:
        assert np.abs(P[before][:, meta.node_a] - side_fk(ma, ta[before], False)).max() < 1e-4 * ha
    if not loops[1]:
        PB = side_fk(mb, tb[after], False) @ yaw_matrix(yaw).T + shift
        assert np.abs(P[after][:, meta.node_b] - PB).max() < 1e-4 * hb


def test_end_to_end_commands_shark_and_man_both_ways(tmp_path, capsys):
    """``map suggest`` shark -> man, then that one map for ``retarget`` both ways
    (man -> shark reads it reversed: legs onto the tail) and ``transition`` both ways."""
    from morphplayer.cli import main
    from morphplayer.io.bvh import read_bvh
    shark, man = data_file("corpus/files/quaternius_shark.glb"), data_file("bvh/02_01.bvh")
    mp = tmp_path / "shark_man.json"
    assert main(["map", "suggest", str(shark), str(man), "-o", str(mp)]) == 0
    pairs = [tuple(p) for p in json.loads(mp.read_text())["pairs"]]
    assert {b for a, b in pairs if a == "Tail"} == {"LeftUpLeg", "RightUpLeg"}
    for src, tgt, name in ((shark, man, "on_man.bvh"), (man, shark, "on_shark.bvh")):
        out = tmp_path / name
        assert main(["retarget", str(src), "--onto", str(tgt), "--map", str(mp), "-o", str(out), "--quiet"]) == 0
        m = read_bvh(out)
        assert m.num_frames > 1 and np.isfinite(m.local_rot).all()
    mf = tmp_path / "morph.json"
    assert main(["map", "suggest", str(shark), str(man), "-o", str(mf), "--for-morph"]) == 0
    for a, b, name in ((shark, man, "s2m"), (man, shark, "m2s")):
        for k, mapf in enumerate((mp, mf)):  # the default map (fitted) and the --for-morph one
            out = tmp_path / f"{name}{k}.bvh"
            assert main(["transition", str(a), str(b), "--map", str(mapf), "-o", str(out), "--length", "0.4"]) \
                == 0, capsys.readouterr().err
            assert np.isfinite(read_bvh(out).local_rot).all()


def test_the_rule_reads_structure_not_names():
    """Every joint of both figures renamed to a number: the same pairs, by place."""
    sh, man = _shark(), _man()

    def anonymous(mo, tag):
        S = mo.skeleton
        A = Skeleton(tuple(f"{tag}{j}" for j in range(S.num_joints)), S.parents, S.offsets, S.rest_rot,
                     S.end_parents, S.end_offsets, None, S.unit, S.scale_to_m)
        return Motion(A, mo.fps, mo.local_rot, mo.root_pos, mo.local_pos)
    ash, aman = anonymous(sh, "j"), anonymous(man, "k")
    want = {(sh.skeleton.index[a], man.skeleton.index[b]) for a, b in _suggest(sh, man).pairs
            if a == "Tail"}
    got = {(ash.skeleton.index[a], aman.skeleton.index[b]) for a, b in _suggest(ash, aman).pairs
           if a == f"j{sh.skeleton.index['Tail']}"}
    assert got == want and len(got) == 2
