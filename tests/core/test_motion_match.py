"""Motion correspondence: known answers on real clips, the documented distance,
window sums, gait periods."""
import numpy as np
import pytest

from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.fk import fk
from morphplayer.core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
from morphplayer.core.motion import Motion
from morphplayer.core.motion_match import (DEFAULT_WEIGHTS, distance_matrix, estimate_period, feature_bones,
                                           find_matches, pose_features, window_costs)
from tests.conftest import data_file


def _bvh(name):
    from morphplayer.io.bvh import read_bvh
    return read_bvh(data_file("bvh/" + name))


def _meta(ma, mb, mapping=None):
    mapping = identity_mapping(ma.skeleton, mb.skeleton) if mapping is None else mapping
    bound, side = bind_for_morph(mapping, ma.skeleton, mb.skeleton)
    return build_meta_skeleton(morph_alignment(bound), side)


@pytest.fixture(scope="module")
def walk():
    return _bvh("02_01.bvh").slice(1)  # without CMU's added T-pose frame


@pytest.mark.parametrize("k", [0, 17, 60])
def test_clip_against_itself_delayed_by_k(walk, k):
    a = walk.slice(k)  # a's frame i is walk's frame i + k
    res = find_matches(_meta(a, walk), a, walk, 0.5)
    best = res.best
    i, j = round(best.a_time * res.rate), round(best.b_time * res.rate)
    assert j - i == k
    assert best.cost < 1e-6
    assert res.rate == walk.fps


def test_two_subjects_matched_in_the_same_gait_phase():
    a, b = _bvh("02_01.bvh").slice(1), _bvh("07_01.bvh").slice(1)
    meta = _meta(a, b)
    L = 0.8
    res = find_matches(meta, a, b, L)
    best = res.best

    def lead(m, t0):
        """Left foot ahead of the right along the direction of travel, over the window."""
        t = t0 + np.linspace(0.0, L, 25)
        lr, rp, lp = m.sample(t)
        wp = fk(m.skeleton, lr, rp, lp)[1]
        fwd = m.root_pos[-1] - m.root_pos[0]
        fwd = fwd * (1, 0, 1) / np.linalg.norm(fwd * (1, 0, 1))
        sk = m.skeleton
        return (wp[:, sk.index["LeftFoot"]] - wp[:, sk.index["RightFoot"]]) @ fwd

    la, lb = lead(a, best.a_time), lead(b, best.b_time)
    big = (np.abs(la) > 0.2 * np.abs(la).max()) & (np.abs(lb) > 0.2 * np.abs(lb).max())
    assert big.sum() >= 10
    assert np.mean(np.sign(la[big]) == np.sign(lb[big])) >= 0.9
    # and the paper's default (first frames) is never better by this distance
    assert best.cost <= res.first_frames_cost


def test_auto_never_worse_than_first_frames_across_skeletons():
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.mapfile import read_mapfile
    a = _bvh("02_01.bvh")
    fox = read_gltf(data_file("gltf/Fox.glb")).animations["Walk"]
    mp = read_mapfile("tests/data/map_cmu_fox.json")
    for ma, mb, loops in ((a, fox, (False, True)), (fox, a, (True, False))):
        res = find_matches(_meta(ma, mb, mp), ma, mb, 0.5, loops)
        assert res.best.cost <= res.first_frames_cost
        assert res.best.cost == pytest.approx(float(np.min(res.costs)))
        assert [m.cost for m in res.matches] == sorted(m.cost for m in res.matches)


def test_distance_is_the_documented_one(walk):
    """d(i, j) = w_dir / nb * sum |u_A - u_B|^2 + w_vel |v_A - v_B|^2 + w_turn (r_A - r_B)^2."""
    b = _bvh("07_01.bvh").slice(1)
    meta = _meta(walk, b)
    fa = pose_features(meta, 0, walk, np.arange(0, 2.0, 1 / 120))
    fb = pose_features(meta, 1, b, np.arange(0, 2.0, 1 / 120))
    D = distance_matrix(fa, fb)
    bones = feature_bones(meta)
    nb = len(bones)
    assert nb >= 20
    for i, j in ((36, 60), (108, 168)):
        A, B = fa[i], fb[j]
        ua, ub = A[:3 * nb].reshape(nb, 3), B[:3 * nb].reshape(nb, 3)
        s = np.sqrt(DEFAULT_WEIGHTS["direction"] / nb)
        # unit directions once the weight is taken out
        assert np.allclose(np.linalg.norm(ua / s, axis=1), 1.0)
        d_dir = DEFAULT_WEIGHTS["direction"] / nb * np.sum(np.sum((ua / s - ub / s) ** 2, axis=1))
        va, vb = A[3 * nb:3 * nb + 3], B[3 * nb:3 * nb + 3]
        d_vel = np.sum((va - vb) ** 2)  # already times w_vel through the sqrt scaling
        d_turn = (A[-1] - B[-1]) ** 2
        assert D[i, j] == pytest.approx(d_dir + d_vel + d_turn, rel=1e-9, abs=1e-12)


def test_features_ignore_where_the_figure_walks(walk):
    """Rotating and moving a clip about +Y leaves its features unchanged."""
    from morphplayer.core.quat import qmul
    ang = 1.1
    yq = np.array([np.cos(ang / 2), 0, np.sin(ang / 2), 0])
    R = np.array([[np.cos(ang), 0, np.sin(ang)], [0, 1, 0], [-np.sin(ang), 0, np.cos(ang)]])
    lr = walk.local_rot.copy()
    lr[:, 0] = qmul(yq, lr[:, 0])
    moved = Motion(walk.skeleton, walk.fps, lr, walk.root_pos @ R.T + (5.0, 0.0, -3.0))
    meta = _meta(walk, moved)
    t = np.arange(0, 1.5, 1 / 60)
    assert np.allclose(pose_features(meta, 0, walk, t), pose_features(meta, 1, moved, t), atol=1e-9)


@pytest.mark.parametrize("shape", [(40, 33), (33, 40), (25, 25), (9, 200)])
def test_window_costs_equal_brute_force(shape):
    """Every entry, both walking directions (taller and wider D), and a
    window count smaller than the most that fits."""
    rng = np.random.default_rng(0)
    D = rng.random(shape)
    K = 7
    n_a, n_b = shape[0] - K + 1, shape[1] - K + 1
    C = window_costs(D, K, n_a, n_b)
    ref = np.mean([D[k:k + n_a, k:k + n_b] for k in range(K)], axis=0)
    np.testing.assert_allclose(C, ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(window_costs(D, K, n_a - 2, n_b - 1), ref[:-2, :-1], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError):
        window_costs(D, K, shape[0], shape[1])


def test_window_longer_than_a_clamped_clip_is_refused(walk):
    short = walk.slice(0, 30)
    with pytest.raises(ValueError, match="longer than B"):
        find_matches(_meta(walk, short), walk, short, 1.0)


def test_gait_periods():
    walk, run = _bvh("02_01.bvh").slice(1), _bvh("02_03.bvh").slice(1)
    meta = _meta(walk, run)
    pw, pr = estimate_period(meta, 0, walk), estimate_period(meta, 1, run)
    # a walking stride (two steps) is about a second, a run's quicker
    assert 0.9 < pw < 1.3 and 0.5 < pr < 0.9 and pr < pw
    # a clip made of exactly repeated cycles gives that cycle
    cyc = walk.slice(0, 121)  # any stretch, repeated: period 120 frames = 1 s
    lr = np.concatenate([cyc.local_rot[:120]] * 3)
    rp = np.concatenate([cyc.root_pos[:120]] * 3)
    rep = Motion(walk.skeleton, walk.fps, lr, rp)
    assert estimate_period(_meta(rep, rep), 0, rep) == pytest.approx(1.0, abs=0.02)


# ---------------------------------------------------------------- windows that fit
def _assert_all_fit(res, ma, mb, extents):
    """Every ranked candidate, and every finite cell of the cost matrix, opens a
    window that ends inside both (clamped) clips."""
    for m in res.matches:
        assert m.a_time + extents[0] <= ma.duration + 1e-9, (m, ma.duration)
        assert m.b_time + extents[1] <= mb.duration + 1e-9, (m, mb.duration)
        assert res.fits(m.a_time, m.b_time)
    na, nb = res.costs.shape
    assert (na - 1) / res.rate + extents[0] <= ma.duration + 1e-9
    assert (nb - 1) / res.rate + extents[1] <= mb.duration + 1e-9
    # ... and the cells are all the starts that fit: one analysis frame later does not
    assert na / res.rate + extents[0] > ma.duration and nb / res.rate + extents[1] > mb.duration


@pytest.mark.parametrize("names, length", [
    (("02_01.bvh", "09_01.bvh"), 0.77),   # used to rank B at 0.467 s: 3.3 ms past B's end (K rounded down)
    (("09_01.bvh", "cmu_12_01_walk.bvh"), 0.3),
    (("01_01.bvh", "02_01.bvh"), 1.01),   # a 23 s clip: the analysis rate is lowered (MAX_FRAMES)
    (("02_03.bvh", "01_01.bvh"), 1.31),
])
def test_every_ranked_candidate_fits_both_clips(names, length):
    ma, mb = (_bvh(n) for n in names)
    res = find_matches(_meta(ma, mb), ma, mb, length)
    _assert_all_fit(res, ma, mb, (length, length))
    if "01_01.bvh" in names:
        assert res.rate < ma.fps


def test_extents_bound_the_candidates():
    """Time warping stretches the window in one clip: given the warped spans,
    only starts whose warped window fits are ranked."""
    ma, mb = _bvh("02_01.bvh"), _bvh("09_01.bvh")
    ext = (1.3, 0.8)                       # A's window covers 1.3 s of A, B's 0.8 s of B
    res = find_matches(_meta(ma, mb), ma, mb, 1.0, extents=ext)
    _assert_all_fit(res, ma, mb, ext)
    assert res.latest_start(0) == pytest.approx(ma.duration - 1.3)
    assert not res.fits(ma.duration - 1.2, 0.0) and res.cost_at(ma.duration - 1.2, 0.0) == np.inf
    assert res.clamp(ma.duration, -1.0) == pytest.approx((ma.duration - 1.3, 0.0))
    with pytest.raises(ValueError, match=r"longer than B") as e:
        find_matches(_meta(ma, mb), ma, mb, 1.0, extents=(1.0, mb.duration + 0.01))
    assert e.value.side == 1


def test_a_looping_clip_wraps_the_window():
    """Fox's Walk (0.71 s) loops: a 1.5 s window onto it is allowed and wraps;
    every start of its cycle is a candidate.  Clamped, the same is refused."""
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.mapfile import read_mapfile
    a = _bvh("02_01.bvh")
    fox = read_gltf(data_file("gltf/Fox.glb")).animations["Walk"]
    meta = _meta(a, fox, read_mapfile("tests/data/map_cmu_fox.json"))
    res = find_matches(meta, a, fox, 1.5, (False, True))
    assert res.costs.shape[1] == int(np.floor(fox.duration * res.rate + 1e-9))   # one cycle
    assert np.all(np.isfinite(res.costs))
    assert all(m.b_time + 1.5 > fox.duration for m in res.matches)              # each one wraps
    assert all(m.a_time + 1.5 <= a.duration + 1e-9 for m in res.matches)        # A is clamped
    assert res.fits(0.0, 5 * fox.duration) and res.latest_start(1) == np.inf
    with pytest.raises(ValueError, match="longer than B"):
        find_matches(meta, a, fox, 1.5, (False, False))


def test_figure_whose_body_root_is_on_the_floor_gets_a_finite_speed_unit():
    """Godot's platformer robot: its root (MASTER, on the floor) holds the body
    and the IK controls, so the body root is at its lowest point and the hip
    height is 0; the hips' speed is then measured in the rest height, and a
    CMU walk into the robot's walk costs what walks cost (it was 5.9e15: the
    velocity divided by 1e-9)."""
    import warnings
    from morphplayer.core.correspondence import Mapping
    from morphplayer.core.motion_match import speed_unit
    from morphplayer.core.retarget import hip_height
    from morphplayer.io.load import load_motion
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_motion(str(data_file("corpus/files/godot_platformer_robot.glb")) + "#walk")
    cmu = _bvh("cmu_12_01_walk.bvh")
    assert hip_height(robot) == 0.0
    assert speed_unit(robot) == robot.skeleton.height()
    assert speed_unit(cmu) == hip_height(cmu)
    pairs = [("Hips", "hip"), ("Spine", "waist"), ("Spine1", "chest"), ("Neck", "neck"), ("Head", "vent")]
    for s, t in (("Left", "r"), ("Right", "l")):
        pairs += [(f"{s}UpLeg", f"{t}-thigh"), (f"{s}Leg", f"{t}-leg"), (f"{s}Foot", f"{t}-foot"),
                  (f"{s}Arm", f"{t}-arm"), (f"{s}ForeArm", f"{t}-forearm")]
    res = find_matches(_meta(cmu, robot, Mapping(tuple(pairs))), cmu, robot, 0.5)
    # direction terms are at most 4; the hips' speeds, a few heights per second
    assert np.isfinite(res.costs).all() and res.best.cost < 4.0 and res.costs.max() < 50.0
