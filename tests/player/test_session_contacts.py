"""The player's foot contacts: on by default, what ``transition`` writes inside
the window, the blend itself outside it, off with :meth:`Session.set_contacts`."""
import numpy as np
import pytest

from morphplayer.core.fk import fk
from morphplayer.core.morph_contacts import plant_morph
from morphplayer.io.load import load_placed
from morphplayer.io.mapfile import read_mapfile
from morphplayer.player.export import bake
from morphplayer.player.session import Character, Session, TransitionSettings
from morphplayer.resources import asset_path


@pytest.fixture(scope="module")
def session():
    ma, _, pa = load_placed(asset_path("dog.bvh"))
    mb, _, pb = load_placed(asset_path("human.bvh"))
    return Session(Character(ma, None, None, "a", pa), Character(mb, None, None, "b", pb),
                   read_mapfile(asset_path("dog_to_human.map.json")), TransitionSettings())


def test_on_by_default_and_the_blend_itself_outside_the_window(session):
    s = session
    assert s.contacts
    track = s.contact_track()
    assert track is not None and track.spans
    assert s.plan.start - 1e-6 <= track.t0 and track.t1 <= s.plan.end + 1.0 / track.fps + 1e-6
    for t in (0.2, s.plan.start - 0.05, s.plan.end + 0.2):
        s.set_contacts(True)
        on = s.evaluate(t)
        s.set_contacts(False)
        off = s.evaluate(t)
        assert np.array_equal(on.world, off.world), t
    s.set_contacts(True)
    t = 0.5 * (s.plan.start + s.plan.end)
    on = s.evaluate(t)
    s.set_contacts(False)
    off = s.evaluate(t)
    s.set_contacts(True)
    assert not np.allclose(on.world, off.world)


def test_the_player_shows_what_transition_writes(session):
    s = session
    bk = bake(s)
    rep = bk.report
    nan = lambda xs: np.array([np.nan if x is None else x for x in xs])  # noqa: E731
    planted = plant_morph(bk.motion, s.meta, s.a.motion, s.b.motion, nan(rep["a_time"]), nan(rep["b_time"]),
                          np.array(rep["weights"]), window=(rep["window"]["start"], rep["window"]["end"])).motion
    _, wp = fk(planted.skeleton, planted.local_rot, planted.root_pos, planted.local_pos)
    size = planted.skeleton.size()
    for k in range(rep["window"]["start"], rep["window"]["end"] + 1, 3):
        f = s.evaluate(k / bk.motion.fps)
        assert np.abs(f.world[:, :3, 3] - wp[k]).max() < 1e-9 * size, k


def test_a_new_setting_rebuilds_the_track(session):
    s = session
    first = s.contact_track()
    s.set_transition(length=1.0)
    try:
        assert s.contact_track() is not first
    finally:
        s.set_transition(length=1.5)


@pytest.fixture(scope="module")
def inertial():
    ma, _, pa = load_placed(asset_path("dog.bvh"))
    mb, _, pb = load_placed(asset_path("human.bvh"))
    return Session(Character(ma, None, None, "a", pa), Character(mb, None, None, "b", pb),
                   read_mapfile(asset_path("dog_to_human.map.json")), TransitionSettings(blend="inertialize"))


def test_the_player_plants_the_inertialization_as_transition_writes_it(inertial):
    """``transition --blend inertialize`` plants its window (commands/transition._plant
    on export.bake's frames and report); the player draws the same, frame by frame
    and in a batch, and the unplanted blend outside the planted span."""
    s = inertial
    assert s.inertial is not None
    track = s.contact_track()
    assert track is not None and track.spans
    bk = bake(s)
    rep = bk.report
    assert rep["blend"] == "inertialize"
    nan = lambda xs: np.array([np.nan if x is None else x for x in xs])  # noqa: E731
    planted = plant_morph(bk.motion, s.meta, s.a.motion, s.b.motion, nan(rep["a_time"]), nan(rep["b_time"]),
                          np.array(rep["weights"]), window=(rep["window"]["start"], rep["window"]["end"])).motion
    assert not np.array_equal(planted.local_rot, bk.motion.local_rot)   # planting changed the window
    _, wp = fk(planted.skeleton, planted.local_rot, planted.root_pos, planted.local_pos)
    size = planted.skeleton.size()
    ks = list(range(rep["window"]["start"], rep["window"]["end"] + 1, 3))
    for k in ks:
        f = s.evaluate(k / bk.motion.fps)
        assert np.abs(f.world[:, :3, 3] - wp[k]).max() < 1e-9 * size, k
    batch = s.evaluate_batch(np.array(ks) / bk.motion.fps)
    assert np.abs(batch._out.world[:, :, :3, 3] - wp[ks]).max() < 1e-9 * size
    t = 0.5 * (s.plan.start + s.plan.end)
    on = s.evaluate(t)
    s.set_contacts(False)
    try:
        off = s.evaluate(t)
        assert s.contact_track() is not None      # kept, just not drawn
    finally:
        s.set_contacts(True)
    assert not np.allclose(on.world, off.world)
    for t in (0.2, s.plan.start - 0.05, s.plan.end + 0.2):   # outside the window: the blend itself
        s.set_contacts(False)
        off = s.evaluate(t)
        s.set_contacts(True)
        assert np.array_equal(s.evaluate(t).world, off.world), t


def test_the_player_plants_the_limited_crossfade_as_transition_writes_it():
    """With joint limits that hold the crossfade's window (tight limits set by
    hand on a few meta joints), ``transition`` plants the limited bake; the
    player's contact track is baked over the same limited window, so it draws
    the same frames (before, its track planted the unlimited window)."""
    from morphplayer.core.joint_limits_derive import limited_joints, limits_from_spec
    ma, _, pa = load_placed(asset_path("dog.bvh"))
    mb, _, pb = load_placed(asset_path("human.bvh"))
    s = Session(Character(ma, None, None, "a", pa), Character(mb, None, None, "b", pb),
                read_mapfile(asset_path("dog_to_human.map.json")), TransitionSettings())
    sk = s.meta.skeleton
    names = [sk.names[j] for j in limited_joints(sk)[:6]]
    s._limits, s._limits_key = limits_from_spec(sk, {n: {"swing": 3.0, "soft": 1.0} for n in names}), s.rig
    assert s._window_needs_limits()
    bk = bake(s)
    assert bk.held   # the limits held the window
    rep = bk.report
    nan = lambda xs: np.array([np.nan if x is None else x for x in xs])  # noqa: E731
    planted = plant_morph(bk.motion, s.meta, s.a.motion, s.b.motion, nan(rep["a_time"]), nan(rep["b_time"]),
                          np.array(rep["weights"]), window=(rep["window"]["start"], rep["window"]["end"])).motion
    _, wp = fk(planted.skeleton, planted.local_rot, planted.root_pos, planted.local_pos)
    size = planted.skeleton.size()
    ks = list(range(rep["window"]["start"] + 1, rep["window"]["end"], 3))
    # the soft limit's nearest-point solve is iterative: its round-off (~1e-9 of
    # the size, measured 1.5e-9) sits above the plain blend's; planting the
    # unlimited window instead is off by a visible amount
    tol = 1e-7 * size
    for k in ks:
        f = s.evaluate(k / bk.motion.fps)
        assert np.abs(f.world[:, :3, 3] - wp[k]).max() < tol, k
    few = ks[:4]   # a crowd (more than MorphRig.SMALL) is drawn unlimited, by design
    batch = s.evaluate_batch(np.array(few) / bk.motion.fps)
    assert np.abs(batch._out.world[:, :, :3, 3] - wp[few]).max() < tol
