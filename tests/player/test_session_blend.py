"""The Session's second blend (TransitionSettings.blend = "inertialize") and
its place in scene files."""
import json

import numpy as np
import pytest

from morphplayer.core.inertialize import shape_weight
from morphplayer.errors import InputError
from morphplayer.player.scene import load_session, read_scene
from morphplayer.player.session import TransitionSettings
from tests.player.test_scene import DEMO, _real_folder, folder, write  # noqa: F401 - fixture
from tests.player.test_session import demo_path


@pytest.fixture(scope="module")
def pair():
    cross = load_session(demo_path())
    inert = load_session(demo_path())
    inert.set_transition(blend="inertialize")
    return cross, inert


def test_same_outside_the_window_b_from_the_switch_on(pair):
    cross, inert = pair
    assert inert.settings.blend == "inertialize" and cross.settings.blend == "crossfade"
    assert inert.plan == cross.plan and inert.inertial is not None and cross.inertial is None
    t0, t1 = inert.window
    size = max(inert.meta.a.size(), inert.meta.b.size())
    for t in (0.3 * t0, t0, t1 + 1e-6, t1 + 0.4):  # before (and at) the switch: A; after the window: B
        fc, fi = cross.evaluate(t), inert.evaluate(t)
        assert np.array_equal(fc.world, fi.world) and fc.w == fi.w
        assert all(np.array_equal(a.skin, b.skin) for a, b in zip(fc.characters, fi.characters))
    # just after the switch: still where A was; A no longer sampled
    f0, f1 = inert.evaluate(t0), inert.evaluate(t0 + 1e-9)
    assert np.abs(f1.world_pos - f0.world_pos).max() < 1e-6 * size
    assert f1.a_time is None and f1.b_time is not None
    # inside: B with a decaying offset, the figure at the shape weight
    t = t0 + 0.4 * (t1 - t0)
    fc, fi = cross.evaluate(t), inert.evaluate(t)
    assert fi.w == pytest.approx(float(shape_weight(0.4, 1.0)))
    assert fi.characters[1].weight == pytest.approx(fi.w)
    assert np.abs(fc.world_pos - fi.world_pos).max() > 1e-3 * size  # another blend
    assert inert.weight_at(t) == pytest.approx(fi.w)
    u, w = zip(*inert.weight_curve(5))
    assert np.allclose(w, shape_weight(np.array(u), 1.0))


def test_batch_equals_single_and_skin_pose_equals_the_fast_path(pair):
    cross, inert = pair
    t0, t1 = inert.window
    times = np.linspace(t0 - 0.2, t1 + 0.2, 7)
    b = inert.evaluate_batch(times)
    for k, t in enumerate(times):
        f = inert.evaluate(t)
        assert np.allclose(b.world[k], f.world, atol=1e-9)
        assert np.allclose(b.characters[0].skin[k], f.characters[0].skin, atol=1e-9)
        assert b.w[k] == pytest.approx(f.w)
        assert np.isnan(b.a_time[k]) == (f.a_time is None)
    # a crowd: outside the window the crossfade's float32 path (2e-5 of the figure, DESIGN.md)
    size = max(inert.meta.a.size(), inert.meta.b.size())
    many = np.linspace(t0 - 1.0, t1 + 1.0, 40)
    bm = inert.evaluate_batch(many)
    for k in (0, 12, 20, 39):
        f = inert.evaluate(many[k])
        assert np.abs(bm.world[k] - f.world).max() < 2e-5 * size and bm.w[k] == pytest.approx(f.w)
    # MorphRig.skin_pose draws a given pose as the fast path does
    rig = cross.rig
    ta, tb, w = cross.plan.times(times)
    lr, root, lp = rig.pose(ta, tb, w)
    got, want = rig.skin_pose(lr, lp, w), rig.evaluate(ta, tb, w)
    from morphplayer.core.fk import fk
    from morphplayer.core.quat import quat_to_mat3
    wr, wp = fk(rig.meta.skeleton, lr, root, lp)
    assert np.abs(got.world[..., :3, 3] - wp).max() < 1e-10
    assert np.abs(got.world[..., :3, :3] - quat_to_mat3(wr)).max() < 1e-10
    assert np.allclose(got.length, want.length, atol=1e-12)
    assert all(np.array_equal(g, h) for g, h in zip(got.sigma, want.sigma))
    # the fast path's own slerp sits 1e-6 of the figure from the readable one (test_blend)
    size = max(rig.meta.a.size(), rig.meta.b.size())
    assert all(np.abs(g - h).max() < 1e-5 * size for g, h in zip(got.skin, want.skin))


def test_bad_blend_raises_and_changes_nothing():
    s = load_session(demo_path())
    before = (s.settings, s.plan)
    with pytest.raises(ValueError, match="unknown blend 'dead'"):
        s.set_transition(blend="dead")
    assert (s.settings, s.plan) == before and s.inertial is None
    with pytest.raises(ValueError):
        TransitionSettings(blend="Crossfade")


def test_scene_files_store_the_blend(folder, tmp_path):
    doc = json.loads(json.dumps(DEMO))
    doc["transition"]["blend"] = "inertialize"
    assert read_scene(write(folder, doc)).transition["blend"] == "inertialize"
    doc["transition"]["blend"] = "dead"
    with pytest.raises(InputError) as e:
        read_scene(write(folder, doc))
    assert 'transition.blend: "dead" is not one of' in e.value.message
    real = _real_folder(tmp_path)
    doc = {"version": 1, "a": {"motion": "dog.glb#Walk"}, "b": {"motion": "human.glb#Walk"},
           "map": "dog_to_human.map.json", "transition": {"at": [5, 10], "length": 0.5, "blend": "inertialize"}}
    s = load_session(write(real, doc))
    assert s.settings.blend == "inertialize" and s.inertial is not None
    from morphplayer.ui.transition_query import transition_file_settings
    assert transition_file_settings(s)["blend"] == "inertialize"
    s.set_transition(blend="crossfade")
    assert "blend" not in transition_file_settings(s)  # the default is not written: old scenes unchanged
