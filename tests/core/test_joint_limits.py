"""Joint limits (core/joint_limits.py): the soft limit's shape, derivation from
real clips, a knee that the unlimited transfer bends backwards, limits by hand."""
import math

import numpy as np
import pytest

from morphplayer.core.correspondence import bind_mapping, identity_mapping
from morphplayer.core.joint_limits import DEFAULT_MARGIN, bone_axes, soft
from morphplayer.core.joint_limits_derive import (derive_limits, limited_joints, limits_from_spec, merge_limits,
                                                  target_limits)
from morphplayer.core.motion import Motion
from morphplayer.core.quat import qconj, qfrom_axis_angle, qmul, qrot
from morphplayer.core.retarget import body_root, retarget
from morphplayer.io.bvh import read_bvh
from tests.conftest import data_file

_cache = {}


def bvh(name) -> Motion:
    if name not in _cache:
        _cache[name] = read_bvh(data_file(f"bvh/{name}"))
    return _cache[name]


def own_limits(m: Motion):
    return derive_limits(m.skeleton, [m.local_rot, m.skeleton.rest_rot[None]])


# ------------------------------------------------------------------ the soft limit
def test_soft_is_identity_inside_c1_at_the_edge_and_asymptotic():
    lo, hi, m = -0.3, 0.5, 0.2
    x = np.linspace(-0.3, 0.5, 101)
    assert np.array_equal(soft(x, lo, hi, m), x)          # inside: bit for bit
    far = np.array([0.5 + 1e3, -0.3 - 1e3, 0.5 + 5.0])
    y = soft(far, lo, hi, m)
    # (tanh reaches 1.0 in floating point only far out)
    assert np.all(y <= hi + m) and y[1] >= lo - m and y[0] == pytest.approx(hi + m)
    assert soft(hi + 3 * m, lo, hi, m) < hi + m
    # C1: the slope just past each edge tends to 1, and it falls monotonically after
    h = 1e-7
    for edge, sgn in ((hi, 1.0), (lo, -1.0)):
        slope = (soft(edge + sgn * 2 * h, lo, hi, m) - soft(edge + sgn * h, lo, hi, m)) / (sgn * h)
        assert slope == pytest.approx(1.0, abs=1e-5)
    xs = np.linspace(hi, hi + 3.0, 3001)
    d = np.diff(soft(xs, lo, hi, m))
    assert np.all(d > 0) and np.all(np.diff(d) <= 1e-15)   # increasing, concave: no snap


# ------------------------------------------------------------------ derived from real clips
@pytest.mark.parametrize("clip", ["02_01.bvh", "07_01.bvh", "cmu_12_01_walk.bvh"])
def test_own_clip_inside_its_derived_limits_unchanged_exactly(clip):
    m = bvh(clip)
    L = own_limits(m)
    assert L.num_joints >= 20
    out, rep = L.apply(m.skeleton, m.local_rot)
    assert np.array_equal(out, m.local_rot) and rep.hits == ()
    assert L.inside(m.local_rot[:, L.indices(m.skeleton)], outer=False).all()


def test_pelvis_and_above_are_not_limited():
    m = bvh("02_01.bvh")
    js = limited_joints(m.skeleton)
    assert 0 not in js and body_root(m.skeleton) not in js
    assert all(np.any(bone_axes(m.skeleton)[j]) for j in js)


def knee_angle(m: Motion, knee: str):
    """Signed knee flexion (degrees) about the axis its own clip flexes about:
    > 0 bent the usual way, < 0 bent backwards; from the world positions of
    hip, knee and ankle."""
    from morphplayer.core.fk import motion_fk
    sk = m.skeleton
    k = sk.index[knee]
    hip, ankle = int(sk.parents[k]), int(sk.children(k)[0])
    _, p = motion_fk(m)
    thigh, shin = p[:, k] - p[:, hip], p[:, ankle] - p[:, k]
    wr, _ = motion_fk(m)
    # the knee's hinge axis in the thigh's frame: the clip's mean bend axis there
    axis_w = np.cross(thigh, shin)
    axis_l = qrot(qconj(wr[:, hip]), axis_w)
    return thigh, shin, axis_l, wr[:, hip]


def signed_flexion(m: Motion, knee: str, hinge_local):
    thigh, shin, _, wr = knee_angle(m, knee)
    hinge = qrot(wr, np.broadcast_to(hinge_local, wr.shape[:-1] + (3,)))
    s = np.sum(np.cross(thigh, shin) * hinge, axis=-1)
    c = np.sum(thigh * shin, axis=-1)
    return np.degrees(np.arctan2(s, c))


@pytest.mark.parametrize("scope", ["all", "hinges"])
def test_a_knee_the_transfer_bends_backwards_is_held_within_its_range(scope):
    """The source's knees bend the other way (each knee's rotation inverted,
    as a bird's leg seen by a human rig): the paper's transfer copies the
    bone directions, so the target's knees bend backwards by tens of degrees;
    limits derived from the target's own clip keep them within its range plus
    the soft margin."""
    tgt = bvh("07_01.bvh")
    src0 = bvh("02_01.bvh")
    lr = src0.local_rot.copy()
    knees = ("LeftLeg", "RightLeg")
    for k in knees:
        j = src0.skeleton.index[k]
        lr[:, j] = qconj(lr[:, j])                     # BVH rest is identity: the bend mirrored
    src = Motion(src0.skeleton, src0.fps, lr, src0.root_pos)
    b = bind_mapping(identity_mapping(src.skeleton, tgt.skeleton), src.skeleton, tgt.skeleton)
    out = retarget(src, tgt.skeleton, b)
    L = target_limits(tgt.skeleton, [tgt.local_rot], scope=scope)
    lim_lr, rep = L.apply(tgt.skeleton, out.local_rot)
    limited = Motion(tgt.skeleton, out.fps, lim_lr, out.root_pos)
    if scope == "hinges":   # the commands' default: knees and elbows only
        assert set(L.names) == {"LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"}
    hit = {h.name: h for h in rep.hits}
    margin = math.degrees(DEFAULT_MARGIN)
    for k in knees:
        _, _, axis_l, _ = knee_angle(tgt, k)
        flexing = np.linalg.norm(axis_l, axis=-1) > 1e-3 * np.linalg.norm(axis_l, axis=-1).max()
        hinge = axis_l[flexing].sum(axis=0)
        hinge /= np.linalg.norm(hinge)
        own = signed_flexion(tgt, k, hinge)
        before = signed_flexion(out, k, hinge)
        after = signed_flexion(limited, k, hinge)
        assert own.min() > -3.0 and own.max() > 30.0   # the target's own knee bends one way only
        assert before.min() < own.min() - 30.0         # unlimited: backwards by tens of degrees
        assert after.min() > own.min() - margin - 1.0  # limited: not past the soft margin
        assert k in hit and hit[k].degrees > 30.0
    # every limited joint ends inside its range plus margin
    assert L.inside(lim_lr[:, L.indices(tgt.skeleton)], outer=True, tol=1e-9).all()


def test_limit_is_continuous_along_a_sweep_past_the_range():
    """A knee swept from inside its range to far past it: the output moves
    continuously (steps no larger than the input's) and stops short of range + margin."""
    m = bvh("02_01.bvh")
    L = own_limits(m)
    j = m.skeleton.index["LeftLeg"]
    k = list(L.names).index("LeftLeg")
    hinge = L.e2[k]  # perpendicular to the flexion direction in the tangent plane: the bend's axis
    base = L.ref[k]
    ang = np.radians(np.linspace(-150.0, 150.0, 3001))
    q = qmul(base[None], qfrom_axis_angle(np.broadcast_to(hinge, (ang.size, 3)), ang))
    lr = np.broadcast_to(m.local_rot[:1], (ang.size,) + m.local_rot.shape[1:]).copy()
    lr[:, j] = q
    out, _ = L.apply(m.skeleton, lr)
    s_in, _, _ = L.measure(lr[:, L.indices(m.skeleton)])
    s_out, _, uv = L.measure(out[:, L.indices(m.skeleton)])
    step_in = np.linalg.norm(np.diff(s_in[:, k], axis=0), axis=-1)
    step_out = np.linalg.norm(np.diff(s_out[:, k], axis=0), axis=-1)
    assert np.all(step_out <= step_in * (1 + 1e-6) + 1e-12)
    assert L.inside(out[:, L.indices(m.skeleton)], outer=True).all()
    inside = L.inside(lr[:, L.indices(m.skeleton)], outer=False)[:, k]
    assert inside.any() and (~inside).any()
    assert np.array_equal(out[inside, j], lr[inside, j])


def test_apply_per_frame_equals_apply_on_the_clip_and_chunks():
    m = bvh("02_01.bvh")
    L = own_limits(bvh("07_01.bvh"))                 # another subject's range: some frames go past
    a, rep = L.apply(m.skeleton, m.local_rot)
    b, _ = L.apply(m.skeleton, m.local_rot, chunk=7)
    assert np.array_equal(a, b) and rep.hits
    for f in (0, 100, 343):
        c, _ = L.apply(m.skeleton, m.local_rot[f:f + 1])
        assert np.allclose(c[0], a[f], atol=1e-12)


# ------------------------------------------------------------------ by hand
def test_limits_from_spec_cone_and_twist():
    m = bvh("02_01.bvh")
    sk = m.skeleton
    spec = {"LeftArm": {"swing": 30.0, "twist": [-10.0, 20.0], "soft": 5.0}}
    L = limits_from_spec(sk, spec)
    j = sk.index["LeftArm"]
    b = bone_axes(sk)[j]
    perp = np.cross(b, [0.0, 0.0, 1.0])
    perp /= np.linalg.norm(perp)
    swings = np.radians([0.0, 20.0, 29.9, 32.0, 36.0, 170.0])
    q = qmul(sk.rest_rot[j][None], qfrom_axis_angle(np.broadcast_to(perp, (6, 3)), swings))
    out = L.limit(q[:, None])[:, 0]
    s = qrot(qmul(qconj(sk.rest_rot[j])[None], out), b)
    got = np.degrees(np.arccos(np.clip(s @ b, -1, 1)))
    assert np.array_equal(out[:3], q[:3])                      # inside the cone: as it was
    assert np.all(got[3:] > 30.0) and np.all(got[3:] <= 35.0 + 1e-9) and np.all(np.diff(got) > 0)
    assert got[3] == pytest.approx(30.0 + 5.0 * math.tanh(2.0 / 5.0), abs=1e-6)  # the soft curve itself
    tw = np.radians([0.0, 19.0, 40.0, -60.0])
    qt = qmul(sk.rest_rot[j][None], qfrom_axis_angle(np.broadcast_to(b, (4, 3)), tw))
    _, tau, _ = L.measure(L.limit(qt[:, None]))
    t = np.degrees(tau[:, 0])
    assert t[:2] == pytest.approx([0.0, 19.0], abs=1e-9) and 20.0 < t[2] < 25.0 and -15.0 < t[3] < -10.0
    with pytest.raises(ValueError, match="lacks"):
        limits_from_spec(sk, {"Tail": {"swing": 10.0}})


def test_map_limits_replace_derived_ones_for_their_joints():
    m = bvh("02_01.bvh")
    derived = own_limits(m)
    given = limits_from_spec(m.skeleton, {"LeftLeg": {"swing": 5.0}})
    both = merge_limits(derived, given)
    assert both.num_joints == derived.num_joints and both.names.count("LeftLeg") == 1
    k = both.names.index("LeftLeg")
    assert both.radii[k] == pytest.approx(np.tan(np.radians([2.5, 2.5])))  # stereographic: tan(angle / 2)
    assert target_limits(m.skeleton, [m.local_rot[:1]]) is None   # a clip that does not move: none known


def test_limit_reports_the_same_excess_it_measures():
    m = bvh("02_01.bvh")
    L = own_limits(bvh("07_01.bvh"))
    q = m.local_rot[:, L.indices(m.skeleton)]
    out, ex = L.limit(q, excess=True)
    assert np.array_equal(out, L.limit(q)) and np.allclose(ex, L.excess(q), rtol=0, atol=1e-12)
    assert (ex > 0).any() and np.array_equal(ex > 0, ~L.inside(q, outer=False))


def test_nearest_point_on_thin_and_round_ellipses_matches_a_dense_search():
    from morphplayer.core import joint_limits as jl
    rng = np.random.default_rng(0)
    for minor in (1e-4, 1.0):   # a hinge's thin range, a round one
        r = np.abs(rng.normal(size=(600, 2))) * np.array([1.0, minor]) + 1e-9
        p = rng.normal(size=(600, 2)) * 2.0
        out = (p[:, 0] / r[:, 0]) ** 2 + (p[:, 1] / r[:, 1]) ** 2 > 1.0
        r, p = r[out], p[out]
        xu, xv, d = getattr(jl, "_closest_on_ellipse")(p[:, 0], p[:, 1], r[:, 0], r[:, 1])
        assert np.abs((xu / r[:, 0]) ** 2 + (xv / r[:, 1]) ** 2 - 1.0).max() < 1e-12
        th = np.linspace(0.0, 2.0 * np.pi, 200001)
        for i in range(0, len(p), 40):
            e = np.stack([r[i, 0] * np.cos(th), r[i, 1] * np.sin(th)], axis=1)
            assert d[i] <= np.sqrt(((e - p[i]) ** 2).sum(axis=1)).min() + 1e-12


def test_a_twist_range_reaching_a_half_turn_bounds_nothing_there():
    m = bvh("02_01.bvh")
    sk = m.skeleton
    L = limits_from_spec(sk, {"LeftArm": {"twist": [-30.0, 180.0]}})
    j = sk.index["LeftArm"]
    b = bone_axes(sk)[j]
    tw = np.radians([-100.0, -20.0, 90.0, 179.0, 180.0])
    q = qmul(sk.rest_rot[j][None], qfrom_axis_angle(np.broadcast_to(b, (5, 3)), tw))[:, None]
    out, ex = L.limit(q, excess=True)
    assert np.array_equal(out[1:], q[1:]) and not ex[1:].any()
    assert ex[0, 0] == pytest.approx(np.radians(70.0)) and not np.array_equal(out[0], q[0])


def test_hinge_scope_widens_the_flexed_end_only():
    """The commands' default (``scope="hinges"``): a knee may flex
    HINGE_REACH further than its clip does, unchanged, while bending it
    backwards is still held; hips, spine and shoulders are left free."""
    from morphplayer.core.joint_limits_derive import HINGE_REACH, hinge_joints
    from morphplayer.core.quat import qfrom_axis_angle
    tgt = bvh("07_01.bvh")
    sk = tgt.skeleton
    assert sorted(sk.names[j] for j in hinge_joints(sk)) == ["LeftForeArm", "LeftLeg", "RightForeArm", "RightLeg"]
    L = target_limits(sk, [tgt.local_rot], scope="hinges")
    k = sk.index["LeftLeg"]
    _, _, axis_l, _ = knee_angle(tgt, "LeftLeg")
    flexing = np.linalg.norm(axis_l, axis=-1) > 1e-3 * np.linalg.norm(axis_l, axis=-1).max()
    hinge = axis_l[flexing].sum(axis=0)
    hinge /= np.linalg.norm(hinge)
    own = signed_flexion(tgt, "LeftLeg", hinge)
    # the knee's local rotation at its deepest flexion, turned further about its own axis
    f = int(np.argmax(own))
    r = tgt.local_rot[f, k]
    ang = 2.0 * np.arccos(min(abs(r[0]), 1.0))
    ax = r[1:] / np.linalg.norm(r[1:]) * np.sign(r[0])
    idx = L.indices(sk)
    i = list(L.names).index("LeftLeg")
    for extra, inside in ((0.5 * HINGE_REACH, True), (-(ang + np.radians(30.0)), False)):
        q = tgt.local_rot[f].copy()
        q[k] = qfrom_axis_angle(ax, np.asarray(ang + extra))
        assert bool(L.inside(q[None, idx], outer=False, tol=0.0)[0, i]) is inside, extra
    assert not ({"LeftUpLeg", "Spine", "LeftArm", "Hips"} & set(L.names))
