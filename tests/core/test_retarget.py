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
from morphplayer.core.transforms import qangle, qconj, qmul, to_scipy
from morphplayer.io.bvh import read_bvh
from morphplayer.io.mapfile import read_mapfile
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
