"""Alignment and motion transfer on real pairs (CMU subjects, Fox) and synthetic cases.

The issue's invariant: for every one-to-one pair (j, j') whose child c is
paired with a direct child c' of j', the world direction of bone j'->c' in
the output equals that of j->c in the source at every frame (< 1 degree).
"""
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core.alignment import align
from morphplayer.core.correspondence import Mapping, bind_mapping, identity_mapping
from morphplayer.core.fk import motion_fk
from morphplayer.core.motion import Motion
from morphplayer.core.retarget import body_root, build_retargeter, hip_height, lowest_points, retarget
from morphplayer.core.skeleton import Skeleton, rotate_rest_frames
from morphplayer.core.quat import qangle, qconj, qmul, qrot, to_scipy
from morphplayer.io.bvh import read_bvh
from morphplayer.io.mapfile import read_mapfile
from morphplayer.resources import assets_dir
from tests.conftest import data_file

MAPS = Path(__file__).resolve().parents[1] / "data"
_cache = {}


def bvh(name) -> Motion:
    if name not in _cache:
        _cache[name] = read_bvh(data_file(f"bvh/{name}"))
    return _cache[name]


def fox(anim="Walk") -> Motion:
    pytest.importorskip("morphplayer.io.gltf")
    from morphplayer.io.gltf import read_gltf
    if "fox" not in _cache:
        _cache["fox"] = read_gltf(data_file("gltf/Fox.glb"))
    return _cache["fox"].animations[anim]


def qdist(a, b):
    """Distance between rotations, precise near zero (arccos is not)."""
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def invariant_bones(b):
    """(source parent, source child, target parent, target child) of every tested bone."""
    S, T = b.source, b.target
    out = []
    for s, t in zip(b.src_idx.tolist(), b.tgt_idx.tolist()):
        if b.tgt_count[t] != 1:
            continue
        for c in np.nonzero(S.parents == s)[0]:
            tc = int(b.src_tgt[c])
            if tc < 0 or T.parents[tc] != t or b.tgt_count[tc] != 1:
                continue
            if np.linalg.norm(S.offsets[c]) < 1e-9 or np.linalg.norm(T.offsets[tc]) < 1e-9:
                continue  # a zero-length bone has no direction
            out.append((s, int(c), t, tc))
    return out


def worst_invariant_deg(src: Motion, out: Motion, b) -> tuple:
    _, ps = motion_fk(src)
    _, pt = motion_fk(out)
    bones = invariant_bones(b)
    worst = 0.0
    for s, c, t, tc in bones:
        ds, dt = ps[:, c] - ps[:, s], pt[:, tc] - pt[:, t]
        cos = np.sum(ds * dt, -1) / np.linalg.norm(ds, axis=-1) / np.linalg.norm(dt, axis=-1)
        worst = max(worst, float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max()))
    return worst, len(bones)


def run(src: Motion, tgt: Skeleton, mapping: Mapping | None = None, **kw):
    m = identity_mapping(src.skeleton, tgt) if mapping is None else mapping
    b = bind_mapping(m, src.skeleton, tgt)
    return retarget(src, tgt, b, **kw), b


# ------------------------------------------------------------------ the invariant
@pytest.mark.parametrize("target", ["07_01.bvh", "cmu_12_01_walk.bvh"])
def test_invariant_cmu_onto_other_subjects(target):
    src, tgt = bvh("02_01.bvh"), bvh(target).skeleton
    out, b = run(src, tgt)
    worst, n = worst_invariant_deg(src, out, b)
    assert n >= 20 and worst < 1.0, (worst, n)
    # target skeleton exactly, source frame count and rate
    assert out.skeleton is tgt and out.num_frames == src.num_frames and out.fps == src.fps


def test_invariant_cmu_walk_onto_fox():
    src, fx = bvh("02_01.bvh"), fox()
    out, b = run(src, fx.skeleton, read_mapfile(MAPS / "map_cmu_fox.json"))
    worst, n = worst_invariant_deg(src, out, b)
    assert n >= 12 and worst < 1.0, (worst, n)


def test_invariant_fox_walk_onto_cmu():
    fx, tgt = fox(), bvh("cmu_12_01_walk.bvh").skeleton
    out, b = run(fx, tgt, read_mapfile(MAPS / "map_fox_cmu.json"))
    worst, n = worst_invariant_deg(fx, out, b)
    assert n >= 12 and worst < 1.0, (worst, n)


def _random_frames(J, seed):
    return Rotation.random(J, random_state=seed).as_quat()[:, [3, 0, 1, 2]]


def test_rotated_rest_frames_of_target_change_nothing():
    src, tgt = bvh("02_01.bvh"), bvh("cmu_12_01_walk.bvh").skeleton
    rot = rotate_rest_frames(tgt, _random_frames(tgt.num_joints, 1))
    # same geometry, other local frames
    assert np.allclose(rot.rest_world()[1], tgt.rest_world()[1], atol=1e-9)
    assert np.abs(rot.rest_rot - tgt.rest_rot).max() > 0.1
    out, b = run(src, tgt)
    out_r, b_r = run(src, rot)
    _, p = motion_fk(out)
    _, pr = motion_fk(out_r)
    assert np.abs(p - pr).max() < 1e-9 * tgt.height()
    assert worst_invariant_deg(src, out_r, b_r)[0] < 1.0


def test_rotated_rest_frames_of_source_change_nothing():
    """Rotated local frames on the source side (its motion re-expressed to move the same)."""
    src, tgt = bvh("02_01.bvh"), bvh("07_01.bvh").skeleton
    S = src.skeleton
    fr = _random_frames(S.num_joints, 2)
    rs = rotate_rest_frames(S, fr)
    # L'_j = inv(F_parent) L_j F_j keeps every world pose: W'_j = W_j F_j
    L = src.local_rot
    Lr = qmul(L, fr)
    Lr[:, 1:] = qmul(qconj(fr[S.parents[1:]]), Lr[:, 1:])
    src_r = Motion(rs, src.fps, Lr, src.root_pos)
    assert np.allclose(motion_fk(src_r)[1], motion_fk(src)[1], atol=1e-9)
    out, _ = run(src, tgt)
    out_r, _ = run(src_r, tgt)
    assert np.abs(motion_fk(out)[1] - motion_fk(out_r)[1]).max() < 1e-9 * tgt.height()


def test_rotated_frames_fox_both_ways():
    fx, tgt = fox(), bvh("cmu_12_01_walk.bvh").skeleton
    m = read_mapfile(MAPS / "map_fox_cmu.json")
    out, _ = run(fx, tgt, m)
    out_r, _ = run(fx, rotate_rest_frames(tgt, _random_frames(tgt.num_joints, 3)), m)
    assert np.abs(motion_fk(out)[1] - motion_fk(out_r)[1]).max() < 1e-9 * tgt.height()


# ---------------------------------------------------------------------- identity
@pytest.mark.parametrize("clip", ["02_01.bvh", "09_01.bvh"])
def test_identity_reproduces_clip(clip):
    src = bvh(clip)
    out, b = run(src, src.skeleton)
    assert b.num_pairs == 31
    _, p0 = motion_fk(src)
    _, p1 = motion_fk(out)
    assert np.abs(p0 - p1).max() < 1e-5 * src.skeleton.height()
    assert np.abs(out.root_pos - src.root_pos).max() < 1e-9 * src.skeleton.height()


def test_identity_fox():
    fx = fox()
    out, _ = run(fx, fx.skeleton)
    assert np.abs(motion_fk(fx)[1] - motion_fk(out)[1]).max() < 1e-5 * fx.skeleton.height()


# -------------------------------------------------------------------------- root
def horizontal_path(m: Motion) -> float:
    _, p = motion_fk(m)
    h = p[:, body_root(m.skeleton)][:, [0, 2]]
    return float(np.linalg.norm(np.diff(h, axis=0), axis=1).sum())


def lows(m: Motion):
    wr, wp = motion_fk(m)
    return lowest_points(m.skeleton, wr, wp)


@pytest.mark.parametrize("case", ["cmu07", "cmu12", "cmu_fox", "fox_cmu"])
def test_root_path_scaled_by_hip_height_and_feet_on_ground(case):
    if case.startswith("cmu0") or case == "cmu12":
        src = bvh("02_01.bvh")
        tgt = bvh("07_01.bvh" if case == "cmu07" else "cmu_12_01_walk.bvh").skeleton
        m = None
    elif case == "cmu_fox":
        src, tgt, m = bvh("02_01.bvh"), fox().skeleton, read_mapfile(MAPS / "map_cmu_fox.json")
    else:
        src, tgt, m = fox(), bvh("cmu_12_01_walk.bvh").skeleton, read_mapfile(MAPS / "map_fox_cmu.json")
    out, _ = run(src, tgt, m, stats_frames=None)
    ratio = hip_height(out) / hip_height(src)   # measured independently, every frame
    assert horizontal_path(out) / horizontal_path(src) == pytest.approx(ratio, rel=0.02)
    # the target starts where the source starts
    _, ps = motion_fk(src)
    _, pt = motion_fk(out)
    sr, tr = body_root(src.skeleton), body_root(tgt)
    assert np.allclose(pt[0, tr, [0, 2]], ps[0, sr, [0, 2]], atol=1e-9)
    # feet reach the ground as the source's do: same median lowest point, and per
    # frame the lowest point above ground scales like the figure
    ls, lt = lows(src), lows(out)
    g = np.median(ls)
    assert abs(np.median(lt) - g) < 1e-6 * hip_height(out)
    tol = {"cmu07": 0.04, "cmu12": 0.04, "cmu_fox": 0.15, "fox_cmu": 0.1}[case]  # measured 0.016-0.075
    assert np.abs((lt - g) - ratio * (ls - g)).max() < tol * hip_height(out)


def test_hip_height_holds_for_quadruped_lying_along_x():
    """Fox remodelled lying along +X (its length on X, its up on Z): same output."""
    src, fx = bvh("02_01.bvh"), fox()
    S = fx.skeleton
    m = read_mapfile(MAPS / "map_cmu_fox.json")
    lie = Rotation.from_matrix([[0, 0, 1], [1, 0, 0], [0, 1, 0]])  # z -> x, y -> z
    rr = S.rest_rot.copy()
    rr[0] = (lie * to_scipy(rr[0])).as_quat()[0][[3, 0, 1, 2]]
    lying = S.with_rest_rot(rr)
    _, wp = lying.rest_world()
    ext = np.ptp(wp, axis=0)
    assert ext[0] > 1.5 * ext[1] and ext[2] > ext[1]  # long along X, lying down
    out, _ = run(src, S, m)
    out_l, _ = run(src, lying, m)
    assert hip_height(out_l) == pytest.approx(hip_height(out), rel=1e-9)
    assert np.abs(motion_fk(out)[1] - motion_fk(out_l)[1]).max() < 1e-6 * S.height()


# ---------------------------------------------------------------- many-to-one
def test_many_to_one_is_normalised_average_of_world_changes():
    src, tgt = bvh("02_01.bvh"), bvh("cmu_12_01_walk.bvh").skeleton
    pairs = [[n, n] for n in src.skeleton.names if n not in ("LeftUpLeg", "RightUpLeg")]
    pairs += [["LeftUpLeg", "LeftUpLeg"], ["RightUpLeg", "LeftUpLeg"]]
    out, b = run(src, tgt, Mapping(pairs))
    al = align(b)
    ws, _ = motion_fk(src)
    wt, _ = motion_fk(out)
    S = src.skeleton
    lu, ru, t = S.joint("LeftUpLeg"), S.joint("RightUpLeg"), tgt.joint("LeftUpLeg")
    dl = qmul(ws[:, lu], qconj(al.src_rest_rot[lu]))
    dr = qmul(ws[:, ru], qconj(al.src_rest_rot[ru]))
    mean = np.stack([to_scipy(np.stack([dl[f], dr[f]])).mean().as_quat()[[3, 0, 1, 2]]
                     for f in range(0, src.num_frames, 7)])  # scipy's chordal mean, independent
    got = qmul(wt[::7, t], qconj(al.tgt_rest_rot[t]))
    assert qdist(got, mean).max() < 1e-9
    # and it lies between the two: no further from either than they are apart
    sep = qangle(dl[::7], dr[::7])
    assert np.all(qangle(got, dl[::7]) <= 0.5 * sep + 1e-9)


# ---------------------------------------------------------------- evaluation paths
@pytest.mark.parametrize("case", ["identity", "cmu_fox", "fox_cmu"])
def test_direct_and_general_paths_agree(case):
    if case == "identity":
        src, tgt, m = bvh("02_01.bvh"), bvh("07_01.bvh").skeleton, None
    elif case == "cmu_fox":
        src, tgt, m = bvh("02_01.bvh"), fox().skeleton, read_mapfile(MAPS / "map_cmu_fox.json")
    else:
        src, tgt, m = fox(), bvh("cmu_12_01_walk.bvh").skeleton, read_mapfile(MAPS / "map_fox_cmu.json")
    b = bind_mapping(m or identity_mapping(src.skeleton, tgt), src.skeleton, tgt)
    assert build_retargeter(b, src).direct and not build_retargeter(b, src, direct=False).direct
    a = retarget(src, tgt, b)
    g = retarget(src, tgt, b, direct=False)
    assert np.abs(a.local_rot - g.local_rot).max() < 1e-12 and np.abs(a.root_pos - g.root_pos).max() < 1e-9


def test_pose_and_sample_match_batch():
    src, tgt = bvh("02_01.bvh"), fox().skeleton
    b = bind_mapping(read_mapfile(MAPS / "map_cmu_fox.json"), src.skeleton, tgt)
    out = retarget(src, tgt, b)
    r = build_retargeter(b, src)
    for f in (0, 17, src.num_frames - 1):
        lr, rp, lp = r.pose(src.local_rot[f], src.root_pos[f])  # one pose, as a live player calls it
        assert lr.shape == (tgt.num_joints, 4) and rp.shape == (3,) and lp.shape == (tgt.num_joints, 3)
        assert np.abs(lr - out.local_rot[f]).max() < 1e-12 and np.abs(rp - out.root_pos[f]).max() < 1e-9
        assert np.abs(lp - out.local_pos[f]).max() < 1e-9
    lr, rp, lp = r.sample(np.array([3, 40]) / src.fps)
    assert np.abs(lr - out.local_rot[[3, 40]]).max() < 1e-9
    assert np.abs(lp - out.local_pos[[3, 40]]).max() < 1e-9
    # between frames: a valid pose between its neighbours
    lr, _, _ = r.sample(3.5 / src.fps)
    assert np.allclose(np.linalg.norm(lr, axis=-1), 1.0)


def test_unmapped_target_joints_keep_rest_rotation():
    src, fx = bvh("02_01.bvh"), fox()
    out, b = run(src, fx.skeleton, read_mapfile(MAPS / "map_cmu_fox.json"))
    un = np.nonzero(b.tgt_count == 0)[0]
    assert {fx.skeleton.names[j] for j in un} >= {"b_Tail01_012", "_rootJoint", "b_Root_00"}
    assert np.array_equal(out.local_rot[:, un], np.broadcast_to(fx.skeleton.rest_rot[un], out.local_rot[:, un].shape))


# ------------------------------------------------------------------ alignment
def bent_limb(twist_deg=0.0):
    """Root -> A -> B -> C -> D: a bent limb whose bend plane turns by twist about A->B."""
    off = np.array([[0, 0, 0], [0, 1, 0], [0, 2, 0], [0, 0, 1.5], [0.8, 0, 0.0]])
    R = Rotation.from_rotvec([0, np.radians(twist_deg), 0])  # about A->B (+Y)
    off[3:] = R.apply(off[3:])
    return Skeleton(["Root", "A", "B", "C", "D"], [-1, 0, 1, 2, 3], off)


def rest_direction_errors(b, al, joints):
    """``(angles (K,) radians, floor)``: the angle between each aligned target bone
    from a joint of ``joints`` to a mapped child and its source bone, measured
    with atan2 (tests/angles.py: arccos cannot resolve 1e-6 degrees), and the
    float64 round-off bound of those directions (16x its estimate), the
    tolerance of an alignment that is exact."""
    from tests.angles import angle_rad, direction_floor_rad
    T = b.target
    mapped = b.tgt_count > 0
    ps = np.zeros((T.num_joints, 3))
    ps[b.tgt_idx] = al.src_rest_pos[b.src_idx]
    tp = al.tgt_rest_pos
    mpar = np.full(T.num_joints, -1)
    for j in range(1, T.num_joints):
        p = T.parents[j]
        mpar[j] = p if mapped[p] else mpar[p]
    U, V = [], []
    for j in joints:
        for d in np.nonzero((mpar == j) & mapped)[0]:
            u, v = ps[d] - ps[j], tp[d] - tp[j]
            if min(np.linalg.norm(u), np.linalg.norm(v)) > 1e-6 * T.height():  # a bone, not a point
                U.append(u)
                V.append(v)
    U, V = np.array(U), np.array(V)
    extent = max(np.abs(ps).max(), np.abs(tp).max())
    shortest = min(np.linalg.norm(U, axis=1).min(), np.linalg.norm(V, axis=1).min())
    return angle_rad(U, V), 16.0 * direction_floor_rad(extent, shortest, int(T.depth.max()) + 1)


def test_twist_solved_from_bend_plane_and_user_offset():
    S, T = bent_limb(0.0), bent_limb(50.0)
    b0 = bind_mapping(identity_mapping(S), S, T)
    al = align(b0)
    assert al.method[1] == "direction+twist"  # A: bone along B, twist from B->C
    # aligned target geometry is the source's: the bend plane was turned back
    assert np.allclose(al.tgt_rest_pos, al.src_rest_pos, atol=1e-9)
    ang, floor = rest_direction_errors(b0, al, range(T.num_joints))
    assert len(ang) == 4 and ang.max() <= floor, (ang, floor)
    # a user twist of 30 degrees on A turns A's frame about A->B; its mapped
    # descendants still point as the source's (the invariant), in the frames they had
    m = Mapping(identity_mapping(S).pairs, twist={"A": 30.0})
    al2 = align(bind_mapping(m, S, T))
    tw = np.array([np.cos(np.radians(15)), 0, np.sin(np.radians(15)), 0])  # 30 deg about +Y
    assert qdist(al2.tgt_rest_rot[1], qmul(tw, al.tgt_rest_rot[1])) < 1e-9
    assert np.allclose(al2.tgt_rest_pos, al.tgt_rest_pos, atol=1e-9)
    assert qdist(al2.tgt_rest_rot[2:], al.tgt_rest_rot[2:]).max() < 1e-9
    # a bend plane too close to the bone axis defines no twist: shortest arc only
    off = np.array([[0, 0, 0], [0, 1, 0], [0, 2, 0], [0.05, 1, 0], [0.0, 1, 0]])
    S3 = Skeleton(["Root", "A", "B", "C", "D"], [-1, 0, 1, 2, 3], off)
    assert align(bind_mapping(identity_mapping(S3), S3, S3)).method[1] == "direction"


def test_user_twist_keeps_invariant_and_turns_joint_about_bone():
    src, tgt = bvh("02_01.bvh"), bvh("07_01.bvh").skeleton
    plain = identity_mapping(src.skeleton, tgt)
    twisted = Mapping(plain.pairs, twist={"LeftForeArm": 90.0})
    b0, b1 = (bind_mapping(m, src.skeleton, tgt) for m in (plain, twisted))
    a0, a1 = align(b0), align(b1)
    j = tgt.joint("LeftForeArm")
    q = qmul(a1.tgt_rest_rot[j], qconj(a0.tgt_rest_rot[j]))  # world rotation added by the twist
    axis = a0.bone_axis[j]
    assert qdist(q, np.concatenate([[np.cos(np.pi / 4)], np.sin(np.pi / 4) * axis])) < 1e-9
    out = retarget(src, tgt, b1)
    assert worst_invariant_deg(src, out, b1)[0] < 1.0


def test_alignment_matches_rest_bone_directions_fox():
    src, fx = bvh("02_01.bvh"), fox()
    b = bind_mapping(read_mapfile(MAPS / "map_cmu_fox.json"), src.skeleton, fx.skeleton)
    al = align(b)
    # every mapped joint with a single reference bone matches it exactly
    single = [j for j in b.mapped_tgt if al.method[j].startswith("direction")]
    assert len(single) >= 10
    # Measured with atan2 against the float64 floor of a bone direction (about
    # 2e-13 rad here; the angles are ~1e-16): al.residual_deg is an arccos,
    # whose floor near 0 (1e-6 degrees) is CPU-dependent.
    ang, floor = rest_direction_errors(b, al, single)
    assert len(ang) >= 10 and ang.max() <= floor, (ang.max(), floor)
    assert al.residual_deg[single].max() < 1e-4   # the diagnostic agrees, at arccos' resolution
    # the aligned skeleton keeps names, hierarchy and offsets
    assert al.target.names == fx.skeleton.names and np.array_equal(al.target.offsets, fx.skeleton.offsets)


def test_retarget_refuses_other_target_skeleton():
    src, tgt = bvh("02_01.bvh"), bvh("07_01.bvh").skeleton
    b = bind_mapping(identity_mapping(src.skeleton, tgt), src.skeleton, tgt)
    fx = fox().skeleton
    with pytest.raises(ValueError):
        retarget(src, fx, b)


def test_alignment_cached_per_binding():
    src, tgt = bvh("02_01.bvh"), bvh("07_01.bvh").skeleton
    m = identity_mapping(src.skeleton, tgt)
    b = bind_mapping(m, src.skeleton, tgt)
    assert align(b) is align(b)
    b2 = bind_mapping(Mapping(m.pairs, twist={"LeftArm": 45.0}), src.skeleton, tgt)
    assert align(b2) is not align(b)
    j = tgt.joint("LeftArm")
    assert qdist(align(b2).tgt_rest_rot[j], align(b).tgt_rest_rot[j]) > 0.1


# ------------------------------------------------- composite bones (issue 10, item 2)
ASSETS = assets_dir()


def dirs_deg(a, b):
    """Angle (degrees) between direction rows, precise near zero (atan2, not arccos)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def composite_deg(src: Motion, out: Motion, pairs, a: str, c: str):
    """Per frame: the angle between source a->c and its partners' in the output."""
    d = dict(pairs)
    _, ps = motion_fk(src)
    _, pt = motion_fk(out)
    S, T = src.skeleton, out.skeleton
    return dirs_deg(ps[:, S.joint(c)] - ps[:, S.joint(a)], pt[:, T.joint(d[c])] - pt[:, T.joint(d[a])])


def bent(m: Motion, joint: str, amp_deg: float, axis=(1.0, 0.0, 0.0)) -> Motion:
    """``m`` with ``joint`` bent about its local ``axis`` by 0..amp degrees (two cycles):
    the real clip, with a middle joint that really moves."""
    from morphplayer.core.quat import qfrom_axis_angle
    F = m.num_frames
    ang = np.radians(amp_deg) * (0.5 + 0.5 * np.sin(np.linspace(0.0, 4.0 * np.pi, F)))
    lr = m.local_rot.copy()
    j = m.skeleton.joint(joint)
    lr[:, j] = qmul(lr[:, j], qfrom_axis_angle(np.asarray(axis), ang))
    return Motion(m.skeleton, m.fps, lr, m.root_pos, m.local_pos, m.name)


def worst_single_child_deg(src: Motion, out: Motion, b) -> tuple:
    """:func:`worst_invariant_deg` over the bones of joints with one reference (a
    branching joint's bones are a least-squares fit, exact only where the two
    skeletons' angles between them agree)."""
    al = align(b)
    _, ps = motion_fk(src)
    _, pt = motion_fk(out)
    bones = [x for x in invariant_bones(b) if al.method[x[2]].startswith("direction")]
    worst = max(dirs_deg(ps[:, c] - ps[:, s], pt[:, tc] - pt[:, t]).max() for s, c, t, tc in bones)
    return float(worst), len(bones)


def plain_transfer(monkeypatch):
    """Retarget without following composite bones (the behaviour before issue 10)."""
    import morphplayer.core.retarget as rt
    monkeypatch.setattr(rt, "build_composite_plan", lambda al: None)


def dog_fox():
    dog = read_bvh(ASSETS / "dog.bvh")
    return dog, fox(), read_mapfile(MAPS / "map_dog_fox.json")


@pytest.mark.parametrize("amp", [0.0, 60.0])
def test_composite_bone_follows_source_through_unpaired_source_joint(amp, monkeypatch):
    """Built-in dog onto Fox, the dog's middle spine joint (Spine1) and front wrists
    in no pair: Fox's Spine01->Spine02 follows the dog's Spine->Chest, whatever
    Spine1 does (the dog's own clip hardly bends it: 0.5 degrees; bent by up to 60)."""
    dog, fx, m = dog_fox()
    src = bent(dog, "Spine1", amp)
    b = bind_mapping(m, src.skeleton, fx.skeleton)
    out = retarget(src, fx.skeleton, b)
    for a, c in [("Spine", "Chest"), ("FrontLeftLower", "FrontLeftPaw"), ("FrontRightLower", "FrontRightPaw")]:
        assert composite_deg(src, out, m.pairs, a, c).max() < 1e-4, (a, c)
    # the paper's invariant on single-child bones holds as before
    worst, n = worst_single_child_deg(src, out, b)
    assert n >= 8 and worst < 1.0, (worst, n)
    if not amp:
        # the figures on the dog's own clip (goal: median < 15 degrees): the
        # hip's chain-aware fit (core/alignment.py, on by default) turns its composite
        # directions to its chains' ends onto the dog's, not its short, steep reference
        # bones (Fox's hip->Spine01 is steep, the dog's flat): hip->chest measured 8.5
        # (26.5 with the plain fit of the unit reference bones, CHAIN_FIT off), hip->neck
        # 2.3 (2.1); the rest residual stays constant over the clip
        hn = composite_deg(src, out, m.pairs, "Hips", "Neck")
        hc = composite_deg(src, out, m.pairs, "Hips", "Chest")
        assert np.median(hc) < 15.0 and np.median(hn) < 15.0, (np.median(hc), np.median(hn))
        assert np.ptp(hc) < 1.0, np.ptp(hc)
        import morphplayer.core.alignment as alignment
        with monkeypatch.context() as mp:
            mp.setattr(alignment, "CHAIN_FIT", False)
            plain = retarget(src, fx.skeleton, bind_mapping(m, src.skeleton, fx.skeleton))
            assert np.median(composite_deg(src, plain, m.pairs, "Hips", "Chest")) > 20.0  # the case (26.5)
    # before: the plain transfer leaves the bend out
    plain_transfer(monkeypatch)
    before = composite_deg(src, retarget(src, fx.skeleton, bind_mapping(m, src.skeleton, fx.skeleton)),
                           m.pairs, "Spine", "Chest")
    if amp:
        assert np.median(before) > 10.0 and before.max() > 25.0  # measured 14.6 / 29.0
    else:
        assert before.max() > 0.2  # measured 0.48


def cmu_daz_pairs(spine):
    """CMU (Hips, LowerBack, Spine, Spine1, Neck, Neck1) against the Daz/Poser naming
    of CMU (hip, abdomen, chest, neck): ``spine`` pairs, limbs by hand."""
    pairs = [list(p) for p in spine]
    for s, t in (("Left", "l"), ("Right", "r")):
        pairs += [[f"{s}UpLeg", f"{t}Thigh"], [f"{s}Leg", f"{t}Shin"], [f"{s}Foot", f"{t}Foot"],
                  [f"{s}Shoulder", f"{t}Collar"], [f"{s}Arm", f"{t}Shldr"], [f"{s}ForeArm", f"{t}ForeArm"],
                  [f"{s}Hand", f"{t}Hand"]]
    return pairs


def test_composite_bones_real_pair_different_spine_counts(monkeypatch):
    """CMU 02_01 onto the corpus's Daz-named CMU skeleton (3 spine joints against 4):
    CMU's Spine and Neck in no pair.  LowerBack->Spine1 (through Spine) follows
    exactly; the other way round, abdomen in no pair, hip->chest goes through two
    unpaired target joints (LowerBack, Spine) from a branching hip: the aim keeps
    the rest residual constant while the chest bends."""
    src = bvh("02_01.bvh")
    daz = read_bvh(data_file("corpus/files/cmu_dazfriendly_03_03.bvh"))
    pairs = cmu_daz_pairs([("Hips", "hip"), ("LowerBack", "abdomen"), ("Spine1", "chest"), ("Neck1", "neck"),
                           ("Head", "head")])
    for amp in (0.0, 40.0):
        s = bent(src, "Spine", amp)
        b = bind_mapping(Mapping(pairs), s.skeleton, daz.skeleton)
        out = retarget(s, daz.skeleton, b)
        assert composite_deg(s, out, pairs, "LowerBack", "Spine1").max() < 1e-4
        assert worst_single_child_deg(s, out, b)[0] < 1.0
    # the other way: daz (hip, abdomen unpaired, chest) onto CMU 01_01's skeleton
    rev = [[t, s] for s, t in cmu_daz_pairs([("Hips", "hip"), ("Spine1", "chest"), ("Neck1", "neck"),
                                             ("Head", "head")])]
    tgt = bvh("01_01.bvh").skeleton
    s = bent(daz, "abdomen", 40.0)
    out = retarget(s, tgt, bind_mapping(Mapping(rev), s.skeleton, tgt))
    after = composite_deg(s, out, rev, "hip", "chest")
    assert np.ptp(after) < 0.5 and np.median(after) < 5.0, (np.ptp(after), np.median(after))  # measured 0.0 / 1.6
    plain_transfer(monkeypatch)
    out0 = retarget(s, tgt, bind_mapping(Mapping(rev), s.skeleton, tgt))
    before = composite_deg(s, out0, rev, "hip", "chest")
    assert np.ptp(before) > 10.0  # the bend was lost


def test_composite_paths_and_live_pose_agree():
    """The composite step follows either transfer path, and pose() gives retarget()'s numbers."""
    dog, fx, m = dog_fox()
    src = bent(dog, "Spine1", 50.0)
    b = bind_mapping(m, src.skeleton, fx.skeleton)
    a = retarget(src, fx.skeleton, b)
    g = retarget(src, fx.skeleton, b, direct=False)
    assert np.abs(a.local_rot - g.local_rot).max() < 1e-12
    r = build_retargeter(b, src)
    lr, rp, lp = r.pose(src.local_rot[7], src.root_pos[7])
    assert np.abs(lr - a.local_rot[7]).max() < 1e-12
    # unpaired target joints keep their rest rotation exactly; paired ones keep the
    # transfer's world rotation (only the joint carrying the bend turns)
    un = np.nonzero(b.tgt_count == 0)[0]
    assert np.array_equal(a.local_rot[:, un], np.broadcast_to(fx.skeleton.rest_rot[un], a.local_rot[:, un].shape))
    al = align(b)
    wa, _ = motion_fk(a)
    ws, _ = motion_fk(src)
    for s_name in ("Chest", "Neck", "FrontLeftPaw"):
        t, s_ = fx.skeleton.joint(dict(m.pairs)[s_name]), src.skeleton.joint(s_name)
        got = qmul(wa[:, t], qconj(al.tgt_rest_rot[t]))
        want = qmul(ws[:, s_], qconj(al.src_rest_rot[s_]))
        assert qdist(got, want).max() < 1e-9, s_name


# ------------------------------------------------ IK-rooted rigs (issue 10, item 4)
def glb(name, anim=None):
    import warnings
    from morphplayer.io.load import load_motion
    key = (name, anim)
    if key not in _cache:
        spec = str(data_file(f"corpus/files/{name}.glb")) + (f"#{anim}" if anim else "")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _cache[key] = load_motion(spec)
    return _cache[key]


def cmu_knight_pairs():
    """CMU names -> Quaternius HumanArmature, written from the corpus labels
    (Body = pelvis, the joint named Hips = spine_lower; .L at +X as CMU's Left)."""
    pairs = [["Hips", "Body"], ["LowerBack", "Hips"], ["Spine", "Abdomen"], ["Spine1", "Torso"],
             ["Neck1", "Neck"], ["Head", "Head"]]
    for s, t in (("Left", "L"), ("Right", "R")):
        pairs += [[f"{s}Shoulder", f"Shoulder.{t}"], [f"{s}Arm", f"UpperArm.{t}"], [f"{s}ForeArm", f"LowerArm.{t}"],
                  [f"{s}Hand", f"Palm.{t}"], [f"{s}UpLeg", f"UpperLeg.{t}"], [f"{s}Leg", f"LowerLeg.{t}"],
                  [f"{s}Foot", f"Foot.{t}"]]
    return pairs


def chain_end(T, wr, wp, c):
    """World position (F, 3) of joint c's end site (its chain's end)."""
    k = int(np.nonzero(T.end_parents == c)[0][0])
    return wp[:, c] + qrot(wr[:, c], T.end_offsets[k])


def test_ik_rooted_feet_of_a_target_end_at_their_legs():
    """CMU 02_01 walk onto Quaternius' knight, whose feet are IK roots hanging from
    the floor bone: each foot sits at its leg's end in every frame and moves with it."""
    src = bvh("02_01.bvh")
    T = glb("quaternius_knight").skeleton
    pairs = cmu_knight_pairs()
    b = bind_mapping(Mapping(pairs), src.skeleton, T)
    out = retarget(src, T, b, stats_frames=None)
    wr, wp = motion_fk(out)
    ws, _ = motion_fk(src)
    al = align(b)
    assert T.names[body_root(T)] == "Body"  # the IK roots on the floor bone are no part of the body
    for side, s_foot in (("L", "LeftFoot"), ("R", "RightFoot")):
        e, c, thigh = T.joint(f"Foot.{side}"), T.joint(f"LowerLeg.{side}"), T.joint(f"UpperLeg.{side}")
        assert T.parents[e] == 0 and not T.is_ancestor(c, e)
        gap = np.linalg.norm(wp[:, e] - chain_end(T, wr, wp, c), axis=-1)
        assert gap.max() < 1e-6 * T.size(), gap.max() / T.size()
        # the feet move with the legs: relative to the pelvis they swing by most of a leg
        leg = np.linalg.norm(wp[0, c] - wp[0, thigh]) * 2
        rel = wp[:, e] - wp[:, T.joint("Body")]
        assert np.ptp(rel[:, 2]) > 0.3 * leg and np.ptp(rel[:, 1]) > 0.05 * leg
        # and turn as the source foot does (its world rotation change from the aligned rest)
        j = src.skeleton.joint(s_foot)
        got = qmul(wr[:, e], qconj(al.tgt_rest_rot[e]))
        want = qmul(ws[:, j], qconj(al.src_rest_rot[j]))
        assert qdist(got, want).max() < 1e-9
    # the rest of the figure is the plain transfer: the invariant holds
    assert worst_single_child_deg(src, out, b)[0] < 1.0
    # feet on the ground as the source's (the effectors count in the lowest point)
    ls, lt = lows(src), lows(out)
    assert abs(np.median(lt) - np.median(ls)) < 1e-6 * hip_height(out)


def test_ik_controls_of_a_quadruped_target_carry_their_hooves():
    """The built-in dog onto Quaternius' horse: hooves (FF.L, FFB.L) hang from IK
    controls on the root, the controls in no pair; each control sits at its leg's
    end, and the paired hoof turns as the dog's paw."""
    dog = read_bvh(ASSETS / "dog.bvh")
    T = glb("quaternius_horse").skeleton
    pairs = [["Hips", "Back"], ["Spine", "Torso"], ["Chest", "Torso2"], ["Neck", "Neck1"], ["Head", "Head"],
             ["Tail1", "Tail1"], ["Tail5", "Tail7"]]
    for s, t in (("Left", "L"), ("Right", "R")):
        pairs += [[f"Front{s}Shoulder", f"FrontShoulder.{t}"], [f"Front{s}Upper", f"FrontUpperLeg.{t}"],
                  [f"Front{s}Lower", f"FrontLowerLeg.{t}"], [f"Front{s}Paw", f"FF.{t}"],
                  [f"Hind{s}Upper", f"BackLeg.{t}"], [f"Hind{s}Lower", f"BackUpperLeg.{t}"],
                  [f"Hind{s}Ankle", f"BackLowerLeg.{t}"], [f"Hind{s}Paw", f"FFB.{t}"]]
    b = bind_mapping(Mapping(pairs), dog.skeleton, T)
    out = retarget(dog, T, b)
    wr, wp = motion_fk(out)
    ws, _ = motion_fk(dog)
    al = align(b)
    for ctl, c, hoof, paw in (("IKFrontLeg.L", "FrontLowerLeg.L", "FF.L", "FrontLeftPaw"),
                              ("IKBackLeg.R", "BackLowerLeg.R", "FFB.R", "HindRightPaw")):
        e, c, h = T.joint(ctl), T.joint(c), T.joint(hoof)
        assert np.linalg.norm(wp[:, e] - chain_end(T, wr, wp, c), axis=-1).max() < 1e-6 * T.size()
        # the control is rigid with the leg's last joint, as at rest
        rel = qmul(qconj(wr[:, c]), wr[:, e])
        rest = qmul(qconj(T.rest_world()[0][c]), T.rest_world()[0][e])
        assert qdist(rel, rest).max() < 1e-9
        # the hoof hangs from its control at its rest offset and turns as the paw
        assert np.abs(wp[:, h] - (wp[:, e] + qrot(wr[:, e], T.offsets[h]))).max() < 1e-9 * T.size()
        j = dog.skeleton.joint(paw)
        got, want = qmul(wr[:, h], qconj(al.tgt_rest_rot[h])), qmul(ws[:, j], qconj(al.src_rest_rot[j]))
        assert qdist(got, want).max() < 1e-9
        assert np.ptp(wp[:, h, 1]) > 0.02 * T.size()  # lifted in the stride


def test_ik_rooted_feet_of_a_source_drive_a_target_foot_in_its_chain():
    """The knight's walk onto a CMU skeleton: the map pairs the knight's IK-rooted
    Foot.L with CMU's LeftFoot (in the leg chain); the target foot turns as the
    source foot, and the shin points from the source's knee to its foot."""
    src = glb("quaternius_knight", "HumanArmature|Walking")
    T = bvh("07_01.bvh").skeleton
    pairs = [[t, s] for s, t in cmu_knight_pairs()]
    b = bind_mapping(Mapping(pairs), src.skeleton, T)
    out = retarget(src, T, b)
    wr, wp = motion_fk(out)
    ws, ps = motion_fk(src)
    al = align(b)
    for side, s in (("L", "Left"), ("R", "Right")):
        e, knee = src.skeleton.joint(f"Foot.{side}"), src.skeleton.joint(f"LowerLeg.{side}")
        f, k = T.joint(f"{s}Foot"), T.joint(f"{s}Leg")
        got, want = qmul(wr[:, f], qconj(al.tgt_rest_rot[f])), qmul(ws[:, e], qconj(al.src_rest_rot[e]))
        assert qdist(got, want).max() < 1e-9
        assert dirs_deg(ps[:, e] - ps[:, knee], wp[:, f] - wp[:, k]).max() < 1e-4


def cmu_astronaut_pairs():
    """CMU names -> Quaternius' astronaut (the knight's names, without palms)."""
    return [p for p in cmu_knight_pairs() if not p[1].startswith("Palm")]


def test_ik_rooted_feet_of_a_target_without_end_sites():
    """CMU 02_01 walk onto Quaternius' astronaut: its feet hang from the root and
    its shins have no end site (the file writes none), so the leg's end is where
    the foot sits on the shin's axis (core/ik_rig.py).  Each foot ends at its
    shin, the shin points from the knee to the foot as the source's does, and
    the feet are on the source's ground."""
    from morphplayer.core.ik_rig import find_ik_rig
    src = bvh("02_01.bvh")
    T = glb("quaternius_astronaut").skeleton
    assert T.end_parents.size == 0
    rig = find_ik_rig(T)
    b = bind_mapping(Mapping(cmu_astronaut_pairs()), src.skeleton, T)
    out = retarget(src, T, b, stats_frames=None)
    wr, wp = motion_fk(out)
    _, ps = motion_fk(src)
    for side, s in (("L", "Left"), ("R", "Right")):
        e, c = T.joint(f"Foot.{side}"), T.joint(f"LowerLeg.{side}")
        assert rig.effectors.get(e) == c
        end = wp[:, c] + qrot(wr[:, c], rig.end[e])
        assert np.linalg.norm(wp[:, e] - end, axis=-1).max() < 1e-6 * T.size()
        # the shin follows the source's knee -> ankle (it was left unaligned: no tip)
        k, a = src.skeleton.joint(f"{s}Leg"), src.skeleton.joint(f"{s}Foot")
        assert dirs_deg(ps[:, a] - ps[:, k], wp[:, e] - wp[:, c]).max() < 1e-4
    ls, lt = lows(src), lows(out)
    assert abs(np.median(lt) - np.median(ls)) < 1e-6 * hip_height(out)


def test_ik_rooted_feet_stay_at_their_legs_with_a_target_aligned_on_a_frame():
    """The knight aligned on a frame of its own walk (--align-pose rest,5): the
    re-posed skeleton keeps the frame's animated foot translation, so the feet
    are still found as effectors and end at their legs in the output."""
    from morphplayer.core.ik_rig import find_ik_rig
    from morphplayer.core.pose_choice import choose_align_pose
    src = bvh("02_01.bvh")
    tgt, frame, _ = choose_align_pose(glb("quaternius_knight", "HumanArmature|Walking"), 5)
    assert frame == 5
    T = tgt.skeleton
    assert {T.names[e] for e in find_ik_rig(T).effectors} == {"Foot.L", "Foot.R"}
    b = bind_mapping(Mapping(cmu_knight_pairs()), src.skeleton, T)
    out = retarget(src, T, b)
    wr, wp = motion_fk(out)
    for side in "LR":
        e, c = T.joint(f"Foot.{side}"), T.joint(f"LowerLeg.{side}")
        assert np.linalg.norm(wp[:, e] - chain_end(T, wr, wp, c), axis=-1).max() < 1e-6 * T.size()
