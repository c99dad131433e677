"""Chain-aware alignment of branching joints (issue 10, item 2; core/alignment.py).

A branching joint is rotated so the composite directions to the ends of its
references' single-reference chains follow the source, not the (often short,
odd) reference bones themselves."""
from __future__ import annotations

import numpy as np
import pytest

import morphplayer.core.alignment as alignment
from morphplayer.core.alignment import align
from morphplayer.core.correspondence import bind_mapping, identity_mapping
from morphplayer.core.quat import qfrom_axis_angle1, qmul1, qrot1
from morphplayer.io.bvh import read_bvh
from morphplayer.resources import assets_dir


def dirs_deg(a, b):
    """Angle (degrees) between direction rows, precise near zero (atan2, not arccos)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def chain_end(al, d):
    while len(al.refs[d]) == 1:
        d = al.refs[d][0]
    return d


def dog_with_moved_branches(scales):
    """The built-in dog, and a copy whose hip's reference bones (Spine, both hind
    legs, Tail1) are re-pointed so that, with each chain below kept as it is,
    the hip -> chain end directions can stay the dog's exactly while the hip's
    reference bones themselves point elsewhere: bone ``k`` becomes
    ``s_k |hip->end_k| u_k - (end_k - d_k)`` (``u_k``: unit hip->end_k).  The
    copy's root is then turned by 70 degrees, so the alignment has work to do."""
    dog = read_bvh(assets_dir() / "dog.bvh").skeleton
    al = align(bind_mapping(identity_mapping(dog), dog, dog))
    wp = al.src_rest_pos
    hip = dog.joint("Hips")
    off = dog.offsets.copy()
    ends = {}
    for d, s in zip(al.refs[hip], scales):
        e = chain_end(al, d)
        to_end = wp[e] - wp[hip]
        off[d] = s * to_end - (wp[e] - wp[d])  # BVH: identity rest rotations, offsets are world
        ends[d] = e
    rest = dog.rest_rot.copy()
    rest[0] = qmul1(qfrom_axis_angle1(np.array([0.6, 0.0, 0.8]), np.radians(70.0)), rest[0])
    return dog, dog.with_rest_rot(rest, off), ends


def unit_bone_fit_composite_deg(al, moved, hip, ends):
    """The hip -> chain end angles the plain fit (Kabsch on the unit reference
    bones, the alignment before issue 10) leaves: each chain below keeps its
    source bone directions, so chain end k lands at ``p_hip + R v_k + (end_k - d_k)``."""
    ps = al.src_rest_pos
    U = np.array([ps[d] - ps[hip] for d in ends])
    V = np.array([qrot1(moved.rest_rot[hip], moved.offsets[d]) for d in ends])  # hip is the root
    u, v = U / np.linalg.norm(U, axis=1, keepdims=True), V / np.linalg.norm(V, axis=1, keepdims=True)
    A, _, Bt = np.linalg.svd(v.T @ u)
    R = (Bt.T * np.array([1.0, 1.0, np.sign(np.linalg.det(Bt.T @ A.T))])) @ A.T
    return [float(dirs_deg(ps[e] - ps[hip], R @ V[i] + ps[e] - ps[d])) for i, (d, e) in enumerate(ends.items())]


def test_branching_joint_follows_chain_end_directions():
    """Where a rotation exists that makes every hip -> chain end direction the
    source's though the hip's own reference bones point elsewhere (a hind leg's
    by 70 degrees), the fit takes the chain ends (largest miss measured 0.10
    degree: the reference bones keep a small weight, their share of the chain's
    reach), where the plain fit of the unit bones misses by 10; the
    single-reference bones below still match exactly."""
    dog, moved, ends = dog_with_moved_branches([1.35, 0.8, 0.8, 1.25])
    b = bind_mapping(identity_mapping(dog, moved), dog, moved)
    al = align(b)
    hip = moved.joint("Hips")
    assert hip == 0 and al.method[hip] == "kabsch"
    ps, pt = al.src_rest_pos, al.tgt_rest_pos
    comp = [float(dirs_deg(ps[e] - ps[hip], pt[e] - pt[hip])) for e in ends.values()]
    bones = [float(dirs_deg(ps[d] - ps[hip], pt[d] - pt[hip])) for d in ends]
    plain = unit_bone_fit_composite_deg(al, moved, hip, ends)
    assert max(comp) < 0.5 and max(plain) > 5.0, (comp, plain)
    assert max(bones) > 30.0, bones  # the reference bones themselves do not match
    single = [j for j in range(moved.num_joints) if len(al.refs[j]) == 1]
    worst = max(float(dirs_deg(ps[al.refs[j][0]] - ps[j], pt[al.refs[j][0]] - pt[j])) for j in single)
    assert len(single) >= 10 and worst < 1e-6, worst


def test_identical_skeletons_still_align_exactly():
    """The same skeleton on both sides (root turned): every bone and every
    composite direction matches to round-off, as with the plain Kabsch fit."""
    dog, moved, ends = dog_with_moved_branches([1.0, 1.0, 1.0, 1.0])
    assert np.allclose(moved.offsets, dog.offsets, atol=1e-12)
    al = align(bind_mapping(identity_mapping(dog, moved), dog, moved))
    ps, pt = al.src_rest_pos, al.tgt_rest_pos
    rows = [(j, d) for j in range(dog.num_joints) for d in al.refs[j]]
    worst = max(float(dirs_deg(ps[d] - ps[j], pt[d] - pt[j])) for j, d in rows)
    assert worst < 1e-6, worst


def test_joints_without_chains_keep_the_plain_fit(monkeypatch):
    """Where no reference of a branching joint has a chain below it (only the
    hip and its references paired), the chain-aware fit changes nothing: the
    aligned rest pose is the plain fit's bit for bit."""
    dog, moved, ends = dog_with_moved_branches([1.35, 0.8, 0.8, 1.25])
    names = ["Hips"] + [moved.names[d] for d in ends]
    from morphplayer.core.correspondence import Mapping
    m = Mapping(tuple((n, n) for n in names))
    on = align(bind_mapping(m, dog, moved))
    monkeypatch.setattr(alignment, "CHAIN_FIT", False)
    off = align(bind_mapping(m, dog, moved))
    assert on.method[0] == off.method[0] == "kabsch"
    assert np.array_equal(on.tgt_rest_rot, off.tgt_rest_rot)


def test_closed_form_reaches_the_optimum(monkeypatch):
    """chain_fit.chain_rotation (weighted Kabsch rounds) on the moved dog's hip
    against a general minimiser of the same cost from many starts: the same
    cost within 1e-6 of the plain fit's, and never above the plain fit's."""
    from scipy.optimize import minimize
    from scipy.spatial.transform import Rotation
    import morphplayer.core.chain_fit as cf
    grabbed = []
    real = cf.chain_rotation

    def grab(*a):
        grabbed.append(a)
        return real(*a)
    dog, moved, ends = dog_with_moved_branches([1.35, 0.8, 0.8, 1.25])
    with monkeypatch.context() as mp:
        mp.setattr(alignment, "chain_rotation", grab)
        align(bind_mapping(identity_mapping(dog, moved), dog, moved))
    assert grabbed
    for a in grabbed:
        X, Y, wb, V, C, U, wc, L1, R0, eps = a
        f = float(cf.chain_cost(real(*a), X, Y, wb, V, C, U, wc))
        f0 = float(cf.chain_cost(R0, X, Y, wb, V, C, U, wc))

        def cost(w):
            return float(cf.chain_cost(Rotation.from_rotvec(w).as_matrix() @ R0, X, Y, wb, V, C, U, wc))
        starts = [np.zeros(3)] + list(Rotation.random(8, random_state=2).as_rotvec())
        best = min(minimize(cost, w, method="BFGS", options={"gtol": 1e-12}).fun for w in starts)
        assert f <= f0 and f - best <= 1e-6 * f0, (f, best, f0)
