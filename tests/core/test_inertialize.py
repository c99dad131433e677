"""Inertialization (core/inertialize.py): the quintic's guarantees, and the
transition's ends, velocities, offsets and bone lengths on real and
synthetic pairs of different skeletons."""
import numpy as np
import pytest

from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.fk import fk
from morphplayer.core.inertialize import Inertialization, quintic, quintic_params, shape_weight
from morphplayer.core.motion import Motion
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.quat import qconj, qfrom_axis_angle, qmul
from morphplayer.core.morph.plan import TransitionPlan
from tests.core.morph.test_rig import _clip, _map, _rig


# ------------------------------------------------------------------ the quintic
def test_quintic_ends_rates_and_no_overshoot():
    rng = np.random.default_rng(3)
    n = 4000
    x0 = rng.uniform(0.0, 2.0, n)
    v0 = rng.normal(0.0, 1.0, n) * rng.choice([0.01, 1.0, 30.0], n)
    coef, T = quintic_params(x0, v0, 0.8)
    P = np.polynomial.polynomial
    assert np.all(T <= 0.8) and np.all(T > 0)
    # x(0) = x0, x'(0) = v0 where it heads for zero, 0 where it moves away (the method's clamp)
    assert np.array_equal(quintic(coef, T, [0.0])[0], x0)
    assert np.array_equal(coef[:, 1], np.minimum(v0, 0.0))
    # x, x', x'' vanish at T (relative to the offset's own scales)
    for k, scale in ((0, x0), (1, x0 / T + np.abs(v0)), (2, x0 / T ** 2 + np.abs(v0) / T)):
        end = np.array([P.polyval(t, P.polyder(c, k)) if k else P.polyval(t, c) for c, t in zip(coef, T)])
        assert np.all(np.abs(end) <= 1e-9 * scale)
    u = np.linspace(0.0, 1.0, 1001)
    x = quintic(coef, T, u)
    assert np.all(x[u >= 0.8] == 0.0)
    # no overshoot: 0 <= x <= x0 (rounding of a degree-5 polynomial: 1e-12 of x0)
    assert x.min(axis=0).min() >= -1e-12 * x0.max()
    assert np.all(x.max(axis=0) <= x0 * (1 + 1e-12))
    # the shape weight: the decay of an offset at rest
    c1, T1 = quintic_params(np.ones(1), np.zeros(1), 1.0)
    assert np.allclose(1.0 - quintic(c1, T1, u)[:, 0], shape_weight(u, 1.0), atol=1e-14)


# ------------------------------------------------------------------ synthetic pair
def _chain(scale, tail):
    names = ["hips", "spine", "neck", "head"] + (["tail"] if tail else [])
    parents = [-1, 0, 1, 2] + ([0] if tail else [])
    off = np.array([[0, 0, 0], [0, 0.3, 0], [0, 0.3, 0], [0, 0.2, 0]] + ([[0, 0, -0.4]] if tail else []), float)
    return Skeleton(tuple(names), np.array(parents), off * scale)


AXES = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])  # spine, neck, head, tail


def _synthetic():
    """A: each joint turning about a fixed axis at a constant rate towards B's
    still pose, the root sinking towards B's height; B: longer bones, no tail."""
    fps, F = 30.0, 31
    t = np.arange(F) / fps
    ang_a = np.stack([0.5 - 0.8 * t, -0.4 + 0.6 * t, 0.3 + 0.2 * t, 0.3 - 0.4 * t], -1)  # (F, 4)
    sa = _chain(1.0, True)
    lr = np.zeros((F, 5, 4))
    lr[:, 0] = (1, 0, 0, 0)
    lr[:, 1:] = qfrom_axis_angle(AXES[None], ang_a)
    ma = Motion(sa, fps, lr, np.stack([0 * t, 1.0 - 0.2 * t, 0 * t], -1))
    sb = _chain(1.5, False)
    ang_b = np.array([0.0, 0.1, 0.3 + 0.2 * 0.9])
    lb = np.zeros((3, 4, 4))
    lb[:, 0] = (1, 0, 0, 0)
    lb[:, 1:] = qfrom_axis_angle(AXES[None, :3], ang_b[None])
    mb = Motion(sb, fps, lb, np.tile([0.0, 0.5, 0.0], (3, 1)))
    return ma, mb


def _world(rig, lr, root, lp):
    return fk(rig.meta.skeleton, lr, root, lp)[1]


def test_synthetic_switch_keeps_position_and_velocity():
    """Every offset heads for zero along its own axis here, so the method keeps
    A's velocity whole: the joints' velocities just after the switch (forward
    differences) equal A's just before (backward differences)."""
    ma, mb = _synthetic()
    rig = _rig(ma, mb, identity_mapping(ma.skeleton, mb.skeleton))
    plan = TransitionPlan(0.25, 0.02, 0.5)
    rig.realign(plan)
    ine = Inertialization(rig, plan)
    size = max(ma.skeleton.size(), mb.skeleton.size())
    h = 1e-5
    t0 = plan.start
    out = _world(rig, *ine.pose(np.array([t0, t0 + 1e-12, t0 + h, t0 + 2 * h]))[:3])
    pa = _world(rig, *rig.pose(np.array([t0 - 2 * h, t0 - h, t0]), 0.0, 0.0))
    assert np.abs(out[1] - pa[2]).max() < 1e-9 * size           # continuity
    v_out = (out[2] - out[1]) / h
    v_a = (pa[2] - pa[1]) / h
    # truncation of one-sided differences: h/2 * |x''| each side, |x''| from second differences
    acc = max(np.abs(out[3] - 2 * out[2] + out[1]).max(), np.abs(pa[2] - 2 * pa[1] + pa[0]).max()) / h ** 2
    tol = h * acc + 1e-9 * size / h
    assert np.abs(v_out - v_a).max() <= tol
    assert np.abs(v_a).max() > 100 * tol                       # the test sees the motion
    # ends on B exactly; bone lengths from A's to B's (the tail shrinks away)
    t = plan.start + np.linspace(0.0, plan.length, 51)
    lr, root, lp, w = ine.pose(t)
    ta, tb, _ = plan.times(t)
    b = rig.pose(ta, tb, 1.0)
    assert np.array_equal(lr[-1], b[0][-1]) and np.array_equal(lp[-1], b[2][-1])
    ln = np.linalg.norm(lp[:, 1:], axis=-1)
    la, lb = rig.meta.length[0][1:], rig.meta.length[1][1:]
    assert np.allclose(ln[0], la, atol=1e-12) and np.allclose(ln[-1], lb, atol=1e-12)
    assert np.all(np.diff(ln, axis=0) * np.sign(lb - la) >= -1e-12)  # monotone, A's to B's
    assert w[0] == 0.0 and w[-1] == 1.0


def angle_precise(a, b):
    """Rotation angle (radians) between unit quaternions ``a`` and ``b (..., 4)``,
    as ``qangle`` but precise near zero: ``2 atan2(|vec(a* b)|, |w(a* b)|)``."""
    d = qmul(qconj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


# ------------------------------------------------------------------ real pairs
REAL = {
    # name: (A, B, map, loops, (a_start, b_start), length)
    "dog -> human (built-in morph)": ("assets/dog.glb#Walk", "assets/human.glb#Walk", "assets/dog_to_human.map.json",
                                      (True, True), (1.0, 1.2), 1.5),
    "cmu 02_01 -> 07_01": ("02_01.bvh", "07_01.bvh", None, (False, False), (1.0, 0.8), 0.6),
}


@pytest.mark.parametrize("case", list(REAL))
def test_real_pairs_continuity_end_offsets_and_lengths(case):
    a_name, b_name, map_name, loops, (ta0, tb0), L = REAL[case]
    ma, mb = _clip(a_name), _clip(b_name)
    mapping = identity_mapping(ma.skeleton, mb.skeleton) if map_name is None else _map(map_name)
    rig = _rig(ma, mb, mapping, loops)
    plan = TransitionPlan(ta0, tb0, L)
    rig.realign(plan)
    ine = Inertialization(rig, plan)
    size = max(ma.skeleton.size(), mb.skeleton.size())
    fps = ma.fps
    t = np.concatenate([[plan.start + 1e-12], plan.start + np.arange(1, int(L * fps) + 8) / fps])
    lr, root, lp, w = ine.pose(t)
    ta, tb, _ = plan.times(t)
    a0 = rig.pose(np.array([plan.a_start]), np.array([plan.b_start]), 0.0)
    # at the switch: A's pose
    assert np.abs(_world(rig, lr[:1], root[:1], lp[:1]) - _world(rig, *a0)).max() < 1e-9 * size
    # from the window's end: B's, bit for bit the crossfade's own B
    after = t >= plan.end
    assert after.sum() >= 3
    b = rig.pose(ta[after], tb[after], 1.0)
    assert np.array_equal(lr[after], b[0]) and np.array_equal(lp[after], b[2]) and np.array_equal(root[after], b[1])
    # in between: no joint's rotation offset from B beyond its value at the switch
    Ls, _, offs = rig.side_poses(ta, tb)
    La0, _, _ = rig.side_poses(np.array([plan.a_start]), np.array([plan.b_start]))
    # atan2, not qangle's arccos: near zero arccos is quantised at ~3e-8 rad,
    # above this bound's 1e-9 (a joint whose offset is ~0 at the switch)
    x0 = angle_precise(La0[0][0], La0[1][0])
    off = angle_precise(lr, Ls[1])
    assert np.all(off <= x0[None] + 1e-9)
    assert off[:-10].max() > 0.05  # there is an offset to decay
    # bone lengths: A's at the switch, B's at the end; between them for bones that do not move
    ln = np.linalg.norm(lp[:, 1:], axis=-1)
    la = np.linalg.norm(rig.side_poses(np.array([plan.a_start]), np.array([plan.b_start]))[2][0][0, 1:], axis=-1)
    lb = np.linalg.norm(offs[1][:, 1:], axis=-1)
    assert np.abs(ln[0] - la).max() < 1e-9 * size
    assert np.abs(ln[after] - lb[after]).max() < 1e-12 * size  # (the crossfade's own rescaling)
    if not rig._animated:
        lo, hi = np.minimum(la, lb[-1]), np.maximum(la, lb[-1])
        assert np.all((ln >= lo - 1e-9 * size) & (ln <= hi + 1e-9 * size))
        assert np.abs(la - lb[-1]).max() > 1e-3 * size  # the figure changes
