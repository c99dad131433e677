"""Analytic two-bone IK: the ankle lands on a reachable target exactly, bone
lengths never change, the knee keeps its plane, the foot its orientation."""
import numpy as np

from morphplayer.core.fk import fk
from morphplayer.core.quat import qmul, qnormalize, qrot3
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.two_bone_ik import apply_chain, solve_two_bone


def chains(n, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3))
    b = a + rng.normal(size=(n, 3))
    c = b + rng.normal(size=(n, 3))
    return rng, a, b, c


def solved(a, b, c, t, normal=None):
    qa, qb = solve_two_bone(a, b, c, t, normal)
    b2 = a + qrot3(qa, b - a)
    c2 = b2 + qrot3(qb, c - b)
    return qa, qb, b2, c2


def test_reachable_targets_are_reached_and_bones_keep_their_lengths():
    rng, a, b, c = chains(2000)
    l1, l2 = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1)
    d = rng.normal(size=a.shape)
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = np.abs(l1 - l2) + rng.uniform(0.0, 1.0, len(a)) * (l1 + l2 - np.abs(l1 - l2))
    t = a + d * r[:, None]
    qa, qb, b2, c2 = solved(a, b, c, t)
    scale = l1 + l2
    assert np.max(np.linalg.norm(c2 - t, axis=1) / scale) < 1e-9
    assert np.max(np.abs(np.linalg.norm(b2 - a, axis=1) - l1) / scale) < 1e-12
    assert np.max(np.abs(np.linalg.norm(c2 - b2, axis=1) - l2) / scale) < 1e-12
    assert np.allclose(np.linalg.norm(qa, axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(qb, axis=1), 1.0, atol=1e-12)


def test_unreachable_targets_get_the_limb_pointing_at_them():
    rng, a, b, c = chains(500, 1)
    l1, l2 = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1)
    d = rng.normal(size=a.shape)
    d /= np.linalg.norm(d, axis=1)[:, None]
    t = a + d * (1.5 * (l1 + l2))[:, None]
    _, _, b2, c2 = solved(a, b, c, t)
    assert np.allclose(np.linalg.norm(c2 - a, axis=1), l1 + l2, rtol=1e-9)
    u = (c2 - a) / np.linalg.norm(c2 - a, axis=1)[:, None]
    assert np.max(np.linalg.norm(u - d, axis=1)) < 1e-6   # the straight limb along the target's direction
    assert np.allclose(np.linalg.norm(b2 - a, axis=1), l1, rtol=1e-12)


def test_the_knee_stays_in_its_plane():
    """A target on the hip-ankle line only bends or straightens the knee: the
    limb's plane (its normal) is kept, the knee on the same side."""
    rng, a, b, c = chains(1000, 2)
    l1, l2 = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1)
    u = (c - a) / np.linalg.norm(c - a, axis=1)[:, None]
    r = np.abs(l1 - l2) + rng.uniform(0.05, 0.95, len(a)) * (l1 + l2 - np.abs(l1 - l2))
    t = a + u * r[:, None]
    _, _, b2, c2 = solved(a, b, c, t)
    n0 = np.cross(c - a, b - a)
    n1 = np.cross(c2 - a, b2 - a)
    n0 /= np.linalg.norm(n0, axis=1)[:, None]
    n1 /= np.linalg.norm(n1, axis=1)[:, None]
    assert np.max(np.linalg.norm(n1 - n0, axis=1)) < 1e-9


def test_a_straight_limb_bends_about_the_hint():
    n = 50
    a = np.zeros((n, 3))
    b = np.tile([0.0, -1.0, 0.0], (n, 1))
    c = np.tile([0.0, -2.0, 0.0], (n, 1))
    t = np.tile([0.0, -1.5, 0.0], (n, 1))
    hint = np.tile([1.0, 0.0, 0.0], (n, 1))      # bend about +X: the knee goes to -Z or +Z, never sideways
    _, _, b2, c2 = solved(a, b, c, t, hint)
    assert np.max(np.abs(c2 - t)) < 1e-12
    assert np.max(np.abs(b2[:, 0])) < 1e-12 and np.min(np.abs(b2[:, 2])) > 0.5


def leg():
    """hip -> twist -> knee -> ankle -> toe, with rest rotations (local frames not aligned)."""
    rng = np.random.default_rng(3)
    names = ("root", "hip", "twist", "knee", "ankle", "toe")
    parents = [-1, 0, 1, 2, 3, 4]
    offsets = [[0, 1, 0], [0.1, 0, 0], [0, -0.2, 0], [0, -0.25, 0.02], [0, -0.4, 0], [0, -0.05, 0.1]]
    rest = qnormalize(rng.normal(size=(6, 4)))
    return Skeleton(names, parents, offsets, rest)


def test_apply_chain_puts_the_ankle_on_target_keeping_the_foot_and_joints_between():
    sk = leg()
    rng = np.random.default_rng(4)
    N = 64
    lr = qnormalize(sk.rest_rot + 0.3 * rng.normal(size=(N, 6, 4)))
    rp = rng.normal(size=(N, 3))
    wr, wp = fk(sk, lr, rp)
    A, B, C = 1, 3, 4
    l1 = np.linalg.norm(wp[:, B] - wp[:, A], axis=1)
    l2 = np.linalg.norm(wp[:, C] - wp[:, B], axis=1)
    d = rng.normal(size=(N, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    t = wp[:, A] + d * (np.abs(l1 - l2) + rng.uniform(0.05, 0.95, N) * (l1 + l2 - np.abs(l1 - l2)))[:, None]
    qa, qb = solve_two_bone(wp[:, A], wp[:, B], wp[:, C], t)
    la, lb, lc = apply_chain(lr, wr, (A, B, C), qa, qb)
    lr2 = lr.copy()
    lr2[:, A], lr2[:, B], lr2[:, C] = la, lb, lc
    wr2, wp2 = fk(sk, lr2, rp)
    assert np.max(np.abs(wp2[:, C] - t)) < 1e-12
    # the foot's world rotation is kept, so the toe keeps its offset from the ankle
    dots = np.abs(np.sum(wr2[:, C] * wr[:, C], axis=-1))
    assert np.max(1.0 - dots) < 1e-12
    assert np.max(np.abs((wp2[:, 5] - wp2[:, C]) - (wp[:, 5] - wp[:, C]))) < 1e-12
    assert np.array_equal(lr2[:, 2], lr[:, 2])      # the twist joint between hip and knee
    # a turn of the foot too (qc): its world rotation becomes qc * W_C
    qc = qnormalize(rng.normal(size=(N, 4)))
    la, lb, lc = apply_chain(lr, wr, (A, B, C), qa, qb, qc)
    lr2[:, A], lr2[:, B], lr2[:, C] = la, lb, lc
    wr3, wp3 = fk(sk, lr2, rp)
    assert np.max(np.abs(wp3[:, C] - t)) < 1e-12
    dots = np.abs(np.sum(wr3[:, C] * qmul(qc, wr[:, C]), axis=-1))
    assert np.max(1.0 - dots) < 1e-12
