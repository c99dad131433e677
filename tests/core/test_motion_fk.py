"""Skeleton validation, Motion sampling and FK invariants."""
import numpy as np
import pytest

from morphplayer.core import Motion, MotionError, Skeleton, SkeletonError, fk, motion_fk
from morphplayer.core.skeleton import rotate_rest_frames
from morphplayer.core.quat import from_scipy, qangle, qslerp
from morphplayer.io.bvh import read_bvh
from scipy.spatial.transform import Rotation
from tests.conftest import data_file


def chain(n=4):
    return Skeleton([f"j{i}" for i in range(n)], [-1] + list(range(n - 1)),
                    [[0, 0, 0]] + [[0, 1, 0]] * (n - 1), end_parents=[n - 1], end_offsets=[[0, 1, 0]])


def test_skeleton_validation():
    with pytest.raises(SkeletonError, match="before its parent"):
        Skeleton(["a", "b", "c"], [-1, 2, 0], np.zeros((3, 3)))
    with pytest.raises(SkeletonError, match="only root"):
        Skeleton(["a", "b"], [-1, -1], np.zeros((2, 3)))
    with pytest.raises(SkeletonError, match="used twice"):
        Skeleton(["a", "a"], [-1, 0], np.zeros((2, 3)))
    with pytest.raises(SkeletonError, match="NaN"):
        Skeleton(["a", "b"], [-1, 0], [[0, 0, 0], [np.nan, 0, 0]])
    s = chain()
    with pytest.raises(KeyError, match="did you mean 'j1'"):
        s.joint("j1x")
    assert s.is_ancestor(0, 3) and not s.is_ancestor(3, 0)
    assert s.height() == pytest.approx(4.0)


def test_motion_validation():
    s = chain()
    lr = np.tile([1.0, 0, 0, 0], (3, 4, 1))
    with pytest.raises(MotionError, match="NaN/inf rotations at frame 1"):
        bad = lr.copy()
        bad[1, 2, 0] = np.nan
        Motion(s, 30, bad, np.zeros((3, 3)))
    with pytest.raises(MotionError, match="expected \\(F, 4, 4\\)"):
        Motion(s, 30, lr[:, :3], np.zeros((3, 3)))
    with pytest.raises(MotionError, match="fps"):
        Motion(s, 0, lr, np.zeros((3, 3)))


def test_motion_validation_finds_nan_inf_and_huge_values_in_every_array():
    """The checks read each array's min and max (no temporaries): a NaN, +inf
    or -inf anywhere, in any layout (the retarget's joint-major rotations
    included), and a coordinate beyond MAX_COORD of either sign, are found and
    named with their frame; a clip at the bound itself passes."""
    from morphplayer.core.motion import MAX_COORD
    s = chain()
    F = 5
    lr = np.tile([1.0, 0, 0, 0], (F, 4, 1))
    rp, lp = np.zeros((F, 3)), np.broadcast_to(s.offsets, (F, 4, 3)).copy()
    joint_major = np.ascontiguousarray(lr.transpose(1, 0, 2)).transpose(1, 0, 2)
    for bad_value in (np.nan, np.inf, -np.inf):
        for what, arrs in (("rotations", 0), ("root positions", 1), ("joint positions", 2), ("rotations", 3)):
            a = [lr.copy(), rp.copy(), lp.copy(), joint_major.copy(order="K")]
            a[arrs][(3, 2) if arrs == 1 else (3, 1, 0)] = bad_value
            args = (a[3] if arrs == 3 else a[0], a[1], a[2])
            with pytest.raises(MotionError, match=f"NaN/inf {what} at frame 3"):
                Motion(s, 30, *args)
    for sign in (1.0, -1.0):
        for what, k in (("root positions", 1), ("joint positions", 2)):
            a = [lr.copy(), rp.copy(), lp.copy()]
            at = (2, 1) if k == 1 else (2, 0, 1)
            a[k][at] = sign * 2 * MAX_COORD
            with pytest.raises(MotionError, match=f"{what} of 2e\\+12 at frame 2"):
                Motion(s, 30, *a)
            a[k][at] = sign * MAX_COORD  # at the bound: fine
            Motion(s, 30, *a)


def _cmu():
    return read_bvh(data_file("bvh/02_01.bvh"))


def test_sample_at_frame_times_is_exact_and_between_is_slerp():
    m = _cmu()
    lr, rp, _ = m.sample(m.times[[0, 5, 100]])
    np.testing.assert_allclose(lr, m.local_rot[[0, 5, 100]], atol=1e-12)
    np.testing.assert_allclose(rp, m.root_pos[[0, 5, 100]], atol=1e-12)
    t = (10 + 0.25) / m.fps
    lr, rp, _ = m.sample(t)
    np.testing.assert_allclose(lr, qslerp(m.local_rot[10], m.local_rot[11], 0.25), atol=1e-12)
    np.testing.assert_allclose(rp, 0.75 * m.root_pos[10] + 0.25 * m.root_pos[11], atol=1e-12)


def test_sample_clamp_and_loop():
    m = _cmu()
    lr, _, _ = m.sample(-1.0)
    np.testing.assert_allclose(lr, m.local_rot[0])
    lr, _, _ = m.sample(m.duration + 5)
    np.testing.assert_allclose(lr, m.local_rot[-1])
    a, _, _ = m.sample(m.duration + 3 / m.fps, mode="loop")
    np.testing.assert_allclose(a, m.local_rot[3], atol=1e-9)
    with pytest.raises(ValueError, match="unknown sample mode"):
        m.sample(0.0, mode="bounce")


def test_fk_batch_equals_single_pose_and_leading_dims():
    m = _cmu()
    wr, wp = motion_fk(m)
    r1, p1 = fk(m.skeleton, m.local_rot[17], m.root_pos[17])
    np.testing.assert_allclose(r1, wr[17], atol=1e-14)
    np.testing.assert_allclose(p1, wp[17], atol=1e-14)
    lr = m.local_rot[:12].reshape(3, 4, 31, 4)
    r2, p2 = fk(m.skeleton, lr, m.root_pos[:12].reshape(3, 4, 3))
    np.testing.assert_allclose(p2.reshape(12, 31, 3), wp[:12], atol=1e-14)
    # Bone lengths are preserved by FK.
    s = m.skeleton
    d = np.linalg.norm(wp[:, 1:] - wp[:, s.parents[1:]], axis=-1)
    np.testing.assert_allclose(d, np.broadcast_to(np.linalg.norm(s.offsets[1:], axis=1), d.shape), atol=1e-9)


def test_fk_local_pos_and_out_buffers():
    s = chain()
    lr = np.tile([1.0, 0, 0, 0], (2, 4, 1))
    lp = np.broadcast_to(s.offsets, (2, 4, 3)).copy()
    lp[1, 2] = [0, 3, 0]
    out = (np.empty((2, 4, 4)), np.empty((2, 4, 3)))
    wr, wp = fk(s, lr, np.zeros((2, 3)), lp, out=out)
    assert wp is out[1]
    np.testing.assert_allclose(wp[1, :, 1], [0, 1, 4, 5])


def test_fk_returns_views_over_its_buffers_that_numpy_treats_as_arrays():
    """Without ``out`` FK hands back transposed views of its component-major
    work buffers (no copy); they must behave as ordinary (..., J, 4) arrays."""
    m = _cmu()
    wr, wp = motion_fk(m)
    assert wr.shape == (m.num_frames, m.skeleton.num_joints, 4) and wp.shape[-1] == 3
    ref_r, ref_p = np.empty_like(wr), np.empty_like(wp)
    fk(m.skeleton, m.local_rot, m.root_pos, out=(ref_r, ref_p))
    np.testing.assert_array_equal(wr, ref_r)
    np.testing.assert_array_equal(wp, ref_p)
    assert wp[10].tobytes() == ref_p[10].tobytes()  # uploads read C order
    lead = fk(m.skeleton, m.local_rot[:6].reshape(2, 3, -1, 4), m.root_pos[:6].reshape(2, 3, 3))
    np.testing.assert_array_equal(lead[1].reshape(6, -1, 3), ref_p[:6])


def test_rotated_rest_frames_keep_geometry():
    s = _cmu().skeleton
    q = from_scipy(Rotation.random(s.num_joints, random_state=1))
    s2 = rotate_rest_frames(s, q)
    _, p1 = s.rest_world()
    _, p2 = s2.rest_world()
    np.testing.assert_allclose(p2, p1, atol=1e-9)
    np.testing.assert_allclose(s2.rest_end_positions(), s.rest_end_positions(), atol=1e-9)
    assert np.all(qangle(s2.rest_rot[1:], s.rest_rot[1:]) > 1e-3)


def test_translated_joints_is_relative_to_the_figure():
    s = chain()
    lr = np.tile([1.0, 0, 0, 0], (2, 4, 1))
    lp = np.broadcast_to(s.offsets, (2, 4, 3)).copy()
    lp[1, 2, 0] += 1e-3            # joint 2 moves by 1e-3 of a 4-unit figure
    lp[1, 3, 0] += 1e-12           # joint 3: round-off, not a translation
    m = Motion(s, 30, lr, np.zeros((2, 3)), lp)
    np.testing.assert_array_equal(m.translated_joints(), [False, False, True, False])
    # The same rig in units 1000x smaller: the same answer.
    s2 = Skeleton(s.names, s.parents, s.offsets / 1000, end_parents=[3], end_offsets=[[0, 1e-3, 0]])
    m2 = Motion(s2, 30, lr, np.zeros((2, 3)), lp / 1000)
    np.testing.assert_array_equal(m2.translated_joints(), [False, False, True, False])
    assert not Motion(s, 30, lr, np.zeros((2, 3))).translated_joints().any()


def test_resampled_keeps_duration_and_both_end_frames():
    """02_01 lasts 343/120 s = 85.75 frames at 30 fps: resampled to 'about 30'
    it gets 87 frames spread over the same 2.858 s, ending on its last frame."""
    m = _cmu()
    r = m.resampled(30.0)
    assert r.num_frames == int(round(m.duration * 30)) + 1 == 87
    assert r.duration == pytest.approx(m.duration, rel=1e-12)
    assert r.fps == pytest.approx(86 / m.duration, rel=1e-12) and abs(r.fps - 30) < 0.5
    np.testing.assert_allclose(r.local_rot[[0, -1]], m.local_rot[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(r.root_pos[[0, -1]], m.root_pos[[0, -1]], atol=1e-12)
    lr, rp, _ = m.sample(r.times)
    np.testing.assert_allclose(r.local_rot, lr, atol=1e-12)
    np.testing.assert_allclose(r.root_pos, rp, atol=1e-12)
    one = m.slice(0, 1).resampled(30.0)   # a single frame has no duration to fit
    assert one.num_frames == 1 and one.fps == 30.0


def test_resampling_a_clip_shorter_than_half_a_frame_keeps_both_ends():
    s = chain()
    lr = np.tile([1.0, 0, 0, 0], (2, 4, 1))
    lr[1, 1] = [np.cos(0.3), np.sin(0.3), 0, 0]
    m = Motion(s, 200.0, lr, np.zeros((2, 3)))       # 2 frames, 5 ms
    r = m.resampled(30.0)
    assert r.num_frames == 2 and r.duration == pytest.approx(m.duration)
    np.testing.assert_allclose(r.local_rot, m.local_rot, atol=1e-12)


def test_deferred_rotations_are_computed_once_under_concurrent_first_reads():
    import threading
    from morphplayer.core.motion import DeferredRotations
    s = chain()
    calls = []
    barrier = threading.Barrier(8)

    def compute():
        calls.append(1)
        return np.tile([1.0, 0, 0, 0], (3, 4, 1))
    m = Motion(s, 30.0, DeferredRotations((3, 4, 4), compute), np.zeros((3, 3)))
    got = []

    def read():
        barrier.wait()
        got.append(m.local_rot)
    threads = [threading.Thread(target=read) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and all(g is got[0] for g in got)
    assert not hasattr(Motion.__new__(Motion), "local_rot")  # AttributeError, not KeyError
