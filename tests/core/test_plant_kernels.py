"""The compiled kernels of the contacts step (core/plant_kernels.py) equal the
numpy paths they replace: chain_world, and the whole planting of real pairs,
to 1e-9 of the skeleton's size (rotations to 1e-9); the anchors/weights and
the contact states exactly."""
import numpy as np
import pytest

import morphplayer.core.plant_kernels as pk
from morphplayer.core.contacts import chain_world, effector_points, limb_chains
from morphplayer.core.foot_plant import plant_contacts
from morphplayer.core.plant_hints import bend_local, toe_turn
from morphplayer.io.load import load_placed
from tests.conftest import ROOT, data_file
from morphplayer.core.two_bone_ik import apply_chain_cm, solve_two_bone_cm
from tests.core.test_foot_plant import cases, pair


@pytest.fixture(scope="module")
def compiled():
    pk.warm_up(block=True)
    if pk.kernel() is None or pk.kernel("ik") is None:
        pytest.skip(f"plant kernels not available: {pk.status()}")
    return pk.kernel()


def numpy_path(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setenv("MORPHPLAYER_KERNELS", "0")
        assert pk.kernel() is None
        return fn()


@pytest.mark.parametrize("translated", [False, True])
def test_chain_world_compiled_equals_numpy(compiled, monkeypatch, translated):
    m = load_placed(data_file("bvh/cmu_12_01_walk.bvh"))[0]
    chains, _ = limb_chains(m.skeleton, m)
    pts = effector_points(chains)
    lp = None
    if translated:  # animated offsets: every joint's own per frame
        rng = np.random.default_rng(3)
        lp = m.skeleton.offsets[None] * (1.0 + 0.1 * rng.standard_normal((m.num_frames, m.skeleton.num_joints, 1)))
    args = (m.skeleton, m.local_rot, m.root_pos, lp, pts)
    W, P, order, slot = chain_world(*args)
    W0, P0, order0, slot0 = numpy_path(monkeypatch, lambda: chain_world(*args))
    assert np.array_equal(order, order0) and np.array_equal(slot, slot0)
    assert np.max(np.abs(P - P0)) < 1e-9 * m.skeleton.size()
    assert np.max(np.abs(W - W0)) < 1e-9


def real_pairs():
    both = {"01_01 onto 12_01": lambda: pair(data_file("bvh/01_01.bvh"), data_file("bvh/cmu_12_01_walk.bvh"),
                                             "identity"),
            "01_01 onto Fox": lambda: pair(data_file("bvh/01_01.bvh"), data_file("gltf/Fox.glb"),
                                           ROOT / "tests" / "data" / "map_cmu_fox.json")}
    both.update(cases())
    return both


@pytest.mark.parametrize("name", list(real_pairs()))
def test_planting_compiled_equals_numpy(compiled, monkeypatch, name):
    s, out, b, r = real_pairs()[name]()
    run = lambda: plant_contacts(out, s, b, hips=(r.h_source, r.h_target), floor=r.ground)  # noqa: E731
    a = run()
    ref = numpy_path(monkeypatch, run)
    assert ref.target_contacts.any()                       # the case plants something
    assert np.array_equal(a.target_contacts, ref.target_contacts)
    assert np.array_equal(a.source_contacts, ref.source_contacts)
    assert np.max(np.abs(a.weights - ref.weights)) < 1e-9
    size = out.skeleton.size()
    assert np.max(np.abs(a.drop - ref.drop)) < 1e-9 * size
    assert np.max(np.abs(a.motion.local_rot - ref.motion.local_rot)) < 1e-9
    assert np.max(np.abs(a.motion.root_pos - ref.motion.root_pos)) < 1e-9 * size


def _random_limbs(rng, F):
    """Random two-bone limbs ``a, b, c (3, F)`` and targets ``t``: every third
    limb straight, every seventh target on the hip (a degenerate swing: no
    swing direction), ``back (F,)`` marking those."""
    a = rng.standard_normal((3, F))
    b = a + rng.standard_normal((3, F))
    c = b + rng.standard_normal((3, F))
    straight = np.arange(F) % 3 == 0
    c[:, straight] = b[:, straight] + 0.7 * (b - a)[:, straight]
    t = a + rng.standard_normal((3, F)) * 1.5
    back = np.arange(F) % 7 == 0
    t[:, back] = a[:, back]
    return a, b, c, t, back


def test_ik_kernel_equals_numpy_straight_limbs_and_degenerate_swings(compiled):
    """Random chains, a third of them straight (with and without a hint), and
    targets on the hip (a degenerate swing: flagged, left untouched for
    numpy's fallback); every other frame equals
    solve_two_bone_cm + apply_chain_cm to 1e-9."""
    rng = np.random.default_rng(7)
    F, n = 600, 3
    a, b, c, t, back = _random_limbs(rng, F)
    unit = lambda q: q / np.sqrt((q * q).sum(0))  # noqa: E731
    W = unit(rng.standard_normal((4, n, F)))
    lr0 = unit(rng.standard_normal((4, F, 5))).transpose(1, 2, 0).copy()   # (F, J, 4)
    qt = unit(rng.standard_normal((4, F)))
    for hint, turn in ((None, None), (unit(rng.standard_normal((3, F))), qt)):
        lr = lr0.copy()
        bad = np.zeros(F, bool)
        pk.kernel("ik")(a, b, c, t, np.zeros((3, 0)) if hint is None else hint, hint is not None,
                       np.zeros((4, 0)) if turn is None else turn, turn is not None, W, 0, 1, 2,
                       np.arange(F), lr, 1, 2, 4, bad)
        qa, qb = solve_two_bone_cm(a, b, c, t, hint)
        ref = apply_chain_cm(*(np.ascontiguousarray(lr0[:, j].T) for j in (1, 2, 4)), W[:, 0], W[:, 1], W[:, 2],
                             qa, qb, turn)
        assert bad[back].all() and bad.sum() == back.sum()
        ok = ~bad
        for j, r in zip((1, 2, 4), ref):
            assert np.max(np.abs(lr[ok, j] - r.T[ok])) < 1e-9
            assert np.array_equal(lr[bad, j], lr0[bad, j])
        assert np.array_equal(lr[:, [0, 3]], lr0[:, [0, 3]])


def _runs_of(rng, F, E, p_toggle):
    """``(F, E)`` bool with runs of every length (toggled at random frames)."""
    return (np.cumsum(rng.random((F, E)) < p_toggle, axis=0) % 2).astype(bool)


def test_anchor_kernel_equals_numpy_exactly(compiled, monkeypatch):
    """The plants' anchors and blend weights, compiled, equal foot_plant's numpy
    path bit for bit: runs touching either end of the clip, runs closer than
    the ramp, a column without runs, one frame."""
    assert pk.kernel("anchor") is not None
    from morphplayer.core import foot_plant
    rng = np.random.default_rng(11)
    cases = [(1, 1, 0.5, 3), (2752, 4, 0.03, 24), (50, 3, 0.3, 10), (40, 2, 0.0, 5)]
    cases += [(int(rng.integers(1, 300)), int(rng.integers(1, 6)), float(rng.uniform(0.01, 0.4)),
               int(rng.integers(1, 30))) for _ in range(60)]
    planted = 0
    for F, E, p, ramp in cases:
        con = _runs_of(rng, F, E, p)
        con[:, -1] &= E == 1  # one column never planted (where E > 1)
        pos = rng.normal(size=(F, E, 3))
        c0, w0 = numpy_path(monkeypatch, lambda: foot_plant._anchored(pos, con, ramp))
        c1, w1 = foot_plant._anchored(pos, con, ramp)
        assert np.array_equal(c0, c1) and np.array_equal(w0, w1), (F, E, p, ramp)
        planted += int(con.any())
    assert planted > 40  # the cases do plant


def test_states_kernel_equals_numpy_exactly(compiled, monkeypatch):
    """The detection's hysteresis, gap filling and dropping, compiled, equal
    contacts' numpy path exactly, over noisy tracks and every bound setting
    (fill and drop off, short, long)."""
    assert pk.kernel("states") is not None
    from morphplayer.core.contacts import ContactSettings, detect_contacts
    rng = np.random.default_rng(12)
    on = 0
    for trial in range(200):
        F, E = int(rng.integers(1, 400)), int(rng.integers(1, 7))
        pos = np.cumsum(rng.normal(size=(F, E, 3)) * rng.uniform(0.001, 0.05), axis=0)
        pos[..., 1] = np.abs(pos[..., 1]) * rng.uniform(0.1, 3.0)
        fps, hip = float(rng.choice([24, 30, 60, 120])), float(rng.uniform(0.5, 1.2))
        st = ContactSettings(min_gap=float(rng.choice([0.0, 0.01, 0.06, 0.3])),
                             min_contact=float(rng.choice([0.0, 0.02, 0.06, 0.4])))
        a = numpy_path(monkeypatch, lambda: detect_contacts(pos, fps, 0.0, hip, st))
        b = detect_contacts(pos, fps, 0.0, hip, st)
        assert np.array_equal(a, b), trial
        on += int(b.any())
    assert on > 50  # the tracks do touch the floor


def test_limb_kernel_equals_the_numpy_hint_and_toe_turn_then_chain_ik_bit_for_bit(compiled):
    """limb_ik makes the straight limb's hint (plant_hints.bend_local carried
    by the hip's rotation) and the toe's yaw (plant_hints.toe_turn) frame by
    frame inside the solve: the same local rotations, bit for bit, as those
    computed in numpy and given to chain_ik; on a subset of frames, straight
    limbs, degenerate swings, tip weights of 0, without a tip and without a
    bend (no hint)."""
    from morphplayer.core import plant_hints
    assert pk.kernel("limb") is not None
    rng = np.random.default_rng(8)
    F, n = 700, 3
    a, b, c, t, _ = _random_limbs(rng, F)
    unit = lambda q: q / np.sqrt((q * q).sum(0))  # noqa: E731
    W = unit(rng.standard_normal((4, n, F)))
    lr0 = unit(rng.standard_normal((4, F, 5))).transpose(1, 2, 0).copy()   # (F, J, 4)
    ptip, pc = rng.standard_normal((3, F)), rng.standard_normal((3, F))
    corr = rng.standard_normal((F, 2, 3))                  # the tip's column is 1 (a strided view, as _plant's)
    w = np.where(rng.random(F) < 0.3, 0.0, rng.random(F))
    ix = np.sort(rng.choice(F, 500, replace=False))
    for local, tip, bent in ((unit(rng.standard_normal(3)), True, True), (None, False, True),
                             (unit(rng.standard_normal(3)), False, False)):
        cc = c if bent else b + 0.5 * (b - a)               # never bent: no hint at all
        loc = bend_local(W[:, 0], a, b, cc) if not bent else local
        qt = toe_turn(t[:, ix], (cc[:, ix] + (ptip - pc)[:, ix]) + (t - cc)[:, ix], ptip[:, ix] + corr[ix, 1].T,
                      w[ix]) if tip else None
        hint = None if loc is None else plant_hints._rot(W[:, 0][:, ix], np.broadcast_to(loc[:, None], (3, len(ix))))
        lr1, lr2 = lr0.copy(), lr0.copy()
        bad1, bad2 = np.zeros(len(ix), bool), np.zeros(len(ix), bool)
        pk.kernel("ik")(a, b, cc, t, np.zeros((3, 0)) if hint is None else hint, hint is not None,
                       np.zeros((4, 0)) if qt is None else qt, qt is not None, W, 0, 1, 2, ix, lr1, 1, 2, 4, bad1)
        pk.kernel("limb")(a, b, cc, t, np.zeros(3) if loc is None else loc, loc is not None, tip, ptip, pc,
                         corr[:, 1], w, W, 0, 1, 2, ix, lr2, 1, 2, 4, bad2)
        assert bad1.any() and np.array_equal(bad1, bad2)
        assert np.array_equal(lr1, lr2)
        assert not np.array_equal(lr1, lr0)


def test_percentile_rows_equals_np_percentile_bit_for_bit():
    """contacts.percentile_rows (the detection's clearance, the plants' floor
    check) is np.percentile(x, q, axis=0) without its set-up: equal bit for
    bit on every length from 1 frame, ties, negative values, q at 0, 2
    (the one used), 50 and 100, and a column with a NaN.  (A tie of -0.0
    with 0.0 may come out with either sign, as partitions order them
    freely; heights above a floor are never -0.0.)"""
    from morphplayer.core.contacts import percentile_rows
    rng = np.random.default_rng(5)
    n = 0
    for F in list(range(1, 40)) + [255, 256, 524, 2751, 2752, 3001]:
        for q in (0.0, 2.0, 37.5, 50.0, 100.0):
            x = rng.normal(size=(F, int(rng.integers(1, 6)))) * 10.0 ** rng.integers(-3, 3)
            if F % 3 == 0:
                x = np.round(x, 1) + 0.0  # ties (no -0.0: partition ties it with 0.0, bits aside)
            ref, got = np.percentile(x, q, axis=0), percentile_rows(x, q)
            assert ref.dtype == got.dtype and ref.shape == got.shape
            assert ref.tobytes() == got.tobytes(), (F, q)
            n += 1
    x = rng.normal(size=(50, 3))
    x[7, 1] = np.nan
    ref, got = np.percentile(x, 2.0, axis=0), percentile_rows(x, 2.0)
    assert np.isnan(got[1]) and ref[[0, 2]].tobytes() == got[[0, 2]].tobytes()
    assert n > 200


def test_desired_targets_compiled_equals_numpy_bit_for_bit(compiled, monkeypatch):
    """foot_plant.desired_targets (steps 3-4: the ankles' desired positions,
    weights and the pelvis drop they need), compiled in one pass
    (plant_desired), equals its numpy lines bit for bit: limbs with and
    without a tip, weights 0 to 1, targets out of reach and within it, the
    floor binding or not, with and without a strength (the morph's fade)."""
    from morphplayer.core import foot_plant as fpl
    from morphplayer.core.contacts import LimbChain
    assert pk.kernel("desired") is not None
    rng = np.random.default_rng(9)
    seen = np.zeros(2, int)
    for trial in range(40):
        F, E = int(rng.integers(1, 400)), 5
        P = rng.normal(size=(F, E, 3))
        corr = rng.normal(size=(F, E, 3)) * 0.2
        corr[..., 1] = 0.0
        wsum = np.clip(rng.normal(0.5, 0.6, size=(F, E)), 0.0, 1.0)
        rows = 7
        Pt = rng.normal(size=(3, rows, F))
        slot = np.arange(rows)
        chains = [(LimbChain("leg", 1, 0, 1, 2, 3, 0), 0, 1), (LimbChain("leg", -1, 4, 5, 6, -1, 1), 2, -1)]
        k = None if trial % 2 else np.clip(rng.normal(0.5, 0.5, F), 0.0, 1.0)
        floor = float(rng.normal()) * 0.5
        got = fpl.desired_targets(P, corr, wsum, chains, Pt, slot, floor, k)
        ref = numpy_path(monkeypatch, lambda: fpl.desired_targets(P, corr, wsum, chains, Pt, slot, floor, k))
        for g, r in zip(got, ref):
            assert g.tobytes() == r.tobytes(), trial
        seen += [(ref[2] > 0).any(), (ref[2] == 0).any()]
    assert (seen > 10).all()   # frames that need a drop, and frames that do not


def _signed_zeros(rng, shape):
    """Random values with exact zeros of both signs among them (their signs must carry through)."""
    x = rng.normal(size=shape)
    x[rng.random(shape) < 0.1] = 0.0
    x[rng.random(shape) < 0.1] = -0.0
    return x


def test_path_products_equal_the_numpy_folds_bit_for_bit(compiled):
    """The retarget's direct path (transfer_paths, compiled) folds each source
    path's rotations with quat.qmul's terms: bit for bit the np.take/qmul fold
    it replaces, paths of 1-4 joints, zeros of either sign included."""
    from morphplayer.core.quat import qmul
    fn = pk.kernel("paths")
    assert fn is not None
    rng = np.random.default_rng(11)
    for trial in range(30):
        N, J, k = int(rng.integers(1, 300)), 9, int(rng.integers(1, 5))
        L = _signed_zeros(rng, (N, J, 4))
        L = L if trial % 2 else np.ascontiguousarray(L.transpose(1, 0, 2)).transpose(1, 0, 2)  # joint-major too
        paths = rng.integers(0, J, size=(int(rng.integers(1, 6)), k))
        ref = np.take(L, paths[:, 0], axis=1)
        for s in range(1, k):
            ref = qmul(ref, np.take(L, paths[:, s], axis=1))
        got = np.empty(ref.shape)
        fn(L, paths, got)
        assert got.tobytes() == ref.tobytes(), trial


def test_speed_and_drop_kernels_equal_numpy_bit_for_bit(compiled, monkeypatch):
    """plant_loops: the detection's horizontal speeds (np.gradient's
    differences, one-sided at the ends, from 2 frames up) and the pelvis
    drop carried into the body root's translation (qrot3 of the parent's
    conjugate, drops of 0 included) equal the numpy lines bit for bit."""
    from morphplayer.core.contacts import horizontal_speed
    from morphplayer.core.quat import qconj, qnormalize, qrot3
    rng = np.random.default_rng(12)
    drop_k = pk.kernel("drop")
    assert pk.kernel("speed") is not None and drop_k is not None
    for F in (2, 3, 4, 57, 400):
        pos = _signed_zeros(rng, (F, 4, 3))
        view = np.ascontiguousarray(pos.transpose(2, 1, 0)).transpose(2, 1, 0)  # as chain_world's rows give it
        ref = numpy_path(monkeypatch, lambda: horizontal_speed(view, 120.0))
        assert horizontal_speed(view, 120.0).tobytes() == ref.tobytes(), F
        W = qnormalize(rng.normal(size=(F, 4))).T.copy()
        drop = np.where(rng.random(F) < 0.3, 0.0, np.abs(rng.normal(size=F)))
        lp = _signed_zeros(rng, (F, 5, 3))
        down = np.zeros((F, 3))
        down[:, 1] = -drop
        want = lp.copy()
        want[:, 2] += qrot3(qconj(W.T), down)
        drop_k(W, drop, lp[:, 2])
        assert lp.tobytes() == want.tobytes(), F


def test_planted_motion_checks_the_joints_it_wrote():
    """The planted clip trusts the rotations it copied from the checked
    retarget output and checks the joints the planting wrote: a NaN there
    is the Motion's own error, naming the frame; finite, the rotations are
    the array given."""
    from morphplayer.core import foot_plant as fpl
    from morphplayer.core.motion import Motion, MotionError
    m = load_placed(data_file("bvh/cmu_12_01_walk.bvh"))[0]
    out = Motion(m.skeleton, m.fps, m.local_rot.copy(), m.root_pos, None, "walk")
    lr = out.local_rot.copy()
    ok = fpl._planted_motion(out, lr, out.root_pos, None, [3, 4])
    assert ok.local_rot is lr and ok.skeleton is out.skeleton and ok.name == "walk"
    lr[5, 4, 2] = np.nan
    with pytest.raises(MotionError, match="NaN/inf rotations at frame 5"):
        fpl._planted_motion(out, lr, out.root_pos, None, [3, 4])


def test_bend_local_compiled_equals_numpy_bit_for_bit(compiled, monkeypatch):
    """plant_hints.bend_local's per-frame terms compiled (plant_loops: the
    bend normals, their lengths, the turn into the hip's frame) give the
    numpy lines' mean bit for bit: every frame or a subsample (F > 256),
    some straight frames (left out), all straight (None)."""
    from morphplayer.core.plant_hints import bend_local
    assert pk.kernel("bend") is not None and pk.kernel("turn") is not None
    rng = np.random.default_rng(13)
    unit = lambda q: q / np.sqrt((q * q).sum(0))  # noqa: E731
    for F in (1, 5, 256, 700, 2752):
        a = rng.standard_normal((3, F))
        b = a + rng.standard_normal((3, F))
        c = b + rng.standard_normal((3, F))
        straight = rng.random(F) < 0.2
        c[:, straight] = b[:, straight] + 0.5 * (b - a)[:, straight]
        wa = unit(rng.standard_normal((4, F)))
        for cc in (c, b + 0.5 * (b - a)):
            ref = numpy_path(monkeypatch, lambda: bend_local(wa, a, b, cc))
            got = bend_local(wa, a, b, cc)
            assert (got is None) == (ref is None) and (ref is None or got.tobytes() == ref.tobytes()), F
