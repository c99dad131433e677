"""Joint limits in the player: the morph window's meta poses held to what both
figures do (core/morph_limits.py), the joints held drawn in their own colour,
a switch to turn them off."""
import numpy as np
import pytest

from morphplayer.core.morph_limits import limit_poses, meta_limits
from morphplayer.player.scene import load_session
from tests.player.test_session import demo_path


@pytest.fixture(scope="module")
def inert():
    s = load_session(demo_path())
    s.set_transition(blend="inertialize")
    return s


def _times(s, n=61):
    t0, t1 = s.window
    return np.linspace(t0, t1, n)[1:-1]


def test_each_figures_own_clip_is_inside_the_meta_limits(inert):
    rig = inert.rig
    L = meta_limits(rig)
    assert L is not None and L.num_joints >= 20
    for s, m in enumerate(rig.motions):
        t = np.arange(m.num_frames) / m.fps
        Ls = rig.side_poses(t, t, sides=(s,))[0][s]
        out, rep = limit_poses(L, rig.meta.skeleton, Ls)
        assert np.array_equal(out, Ls) and rep.hits == ()


def test_window_poses_are_limited_smoothly_and_flagged(inert):
    """Inertialization's decaying offset takes some meta joints past both
    figures' ranges: with limits on they stay within range + margin, the
    frames say which joints, and the pose moves continuously."""
    ts = _times(inert)
    L = inert.joint_limits
    flagged = []
    for t in ts:
        f = inert.evaluate(t)
        flagged.append(f.limited is not None)
    assert any(flagged)
    # the limited poses (as the player draws them) lie inside range + margin
    lr, _, lp, _ = inert.inertial.pose(ts)
    out, rep = limit_poses(L, inert.meta.skeleton, lr)
    idx = L.indices(inert.meta.skeleton)
    assert L.inside(out[:, idx], outer=True, tol=1e-9).all()
    assert [bool(x) for x in rep.mask.any(axis=1)] == flagged
    # the drawn skeleton carries the mask
    from morphplayer.render.session_frames import meta_skeleton_draw
    k = flagged.index(True)
    f = inert.evaluate(ts[k])
    d = meta_skeleton_draw(inert, f)
    assert d.highlight is not None and np.array_equal(d.highlight, f.limited) and d.highlight.any()
    # continuous: a step of the timeline moves the figure by about as much as without limits
    size = max(inert.meta.a.size(), inert.meta.b.size())
    pos = np.array([inert.evaluate(t).world_pos for t in ts])
    inert.set_limits(False)
    try:
        assert inert.joint_limits is None and inert.evaluate(ts[k]).limited is None
        free = np.array([inert.evaluate(t).world_pos for t in ts])
    finally:
        inert.set_limits(True)
    step = np.abs(np.diff(pos, axis=0)).max()
    step_free = np.abs(np.diff(free, axis=0)).max()
    assert step < 1.5 * step_free + 1e-6 * size
    assert np.abs(pos - free).max() > 1e-4 * size        # the limits did move something


def test_batch_agrees_with_single_frames_under_limits(inert):
    ts = _times(inert, 9)
    b = inert.evaluate_batch(ts)
    for k, t in enumerate(ts):
        f = inert.evaluate(t)
        assert np.allclose(b.world[k], f.world, atol=1e-9)
        assert np.allclose(b.characters[1].skin[k], f.characters[1].skin, atol=1e-9)


def test_outside_the_window_nothing_changes():
    s = load_session(demo_path())
    t0, t1 = s.window
    for t in (0.5 * t0, t1 + 0.3):
        f = s.evaluate(t)
        s.set_limits(False)
        g = s.evaluate(t)
        s.set_limits(True)
        assert f.limited is None and np.array_equal(f.world, g.world)


def test_per_joint_colours_are_packed_for_the_gpu():
    from morphplayer.render.skeleton_draw import SkeletonDrawer
    m = np.tile(np.eye(4), (3, 1, 1))
    col = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 0.5]], float)
    rows = SkeletonDrawer._pack(m, col)
    assert rows.shape == (3, 20) and np.array_equal(rows[:, 16:], col.astype("f4"))
    assert np.array_equal(SkeletonDrawer._pack(m, np.array([0.1, 0.2, 0.3, 1.0]))[:, 16:],
                          np.tile(np.array([0.1, 0.2, 0.3, 1.0], "f4"), (3, 1)))


def test_a_window_inside_every_range_is_drawn_bit_for_bit_as_without_limits():
    """The built-in crossfade stays inside both figures' ranges: with limits
    on the player draws it by its fast path, exactly as with them off."""
    s = load_session(demo_path())
    assert s.joint_limits is not None and not s._window_needs_limits()
    for t in _times(s, 9):
        f = s.evaluate(t)
        s.set_limits(False)
        g = s.evaluate(t)
        s.set_limits(True)
        assert f.limited is None and np.array_equal(f.world, g.world)
        assert all(np.array_equal(a.skin, b.skin) for a, b in zip(f.characters, g.characters))
