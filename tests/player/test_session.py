"""The live Session: loading, evaluate(t), intents between frames, batches."""
import math

import numpy as np
import pytest

from morphplayer.core.morph import yaw_matrix
from morphplayer.core.fk import fk
from morphplayer.core.skinning import skinning_matrices
from morphplayer.core.quat import qmul
from morphplayer.player import Session, load_session
from morphplayer.player.session import Character, TransitionSettings, looks_like_loop
from morphplayer.resources import assets_dir
from tests.conftest import data_file


def demo_path():
    p = assets_dir() / "demo.scene.json"
    if not p.exists():
        pytest.skip("built-in assets not generated yet")
    return p


@pytest.fixture(scope="module")
def demo():
    return load_session(demo_path())


def _own_skin(c: Character, t: float, yaw=0.0, shift=(0, 0, 0)):
    m = c.motion
    lr, rp, lp = m.sample(np.array([t]), "loop" if c.loop else "clamp")
    if c.loop:
        rp = rp + math.floor(t * m.fps / (m.num_frames - 1)) * (m.root_pos[-1] - m.root_pos[0]) * (1, 0, 1)
    wr, wp = fk(m.skeleton, lr, rp, lp)
    wr = qmul(np.array([math.cos(yaw / 2), 0, math.sin(yaw / 2), 0]), wr[0])
    wp = wp[0] @ yaw_matrix(yaw).T + np.asarray(shift)
    jm = np.array([m.skeleton.index[n] for n in c.mesh.skeleton.names])
    return skinning_matrices(wr[jm], wp[jm], c.mesh.inverse_bind)


def test_demo_scene_frames(demo):
    s = demo
    assert s.a.mesh is not None and s.b.mesh is not None
    assert s.a.loop and s.b.loop  # the built-in walks are cycles
    t0, t1 = s.window
    assert 0 <= t0 < t1 <= s.duration and t1 - t0 == pytest.approx(1.5)
    M = s.meta.num_joints
    f = s.evaluate(0.5 * t0)
    assert f.w == 0.0 and f.b_time is None and f.a_time == pytest.approx(0.5 * t0) and f.phase == "a"
    assert f.world.shape == (M, 4, 4) and f.bone_length.shape == (M,)
    a, b = f.characters
    assert a.weight == 1.0 and b.weight == 0.0
    assert a.skin.shape == (len(s.a.mesh.skeleton.names), 4, 4)
    size = s.a.motion.skeleton.size()
    # before: A's mesh skinned exactly as A's own clip would skin it
    assert np.abs(a.skin - _own_skin(s.a, s.plan.times(f.time)[0])).max() < 1e-6 * size
    # after: B's, re-aligned
    f = s.evaluate(t1 + 0.3)
    assert f.w == 1.0 and f.a_time is None and f.phase == "b"
    yaw, shift = s.realignment
    tb = s.plan.times(f.time)[1]  # b_time is wrapped into the clip; the cycles carry the root on
    assert f.b_time == pytest.approx(tb % s.b.motion.duration)
    assert np.abs(f.characters[1].skin - _own_skin(s.b, tb, yaw, shift)).max() < 1e-6 * size
    # inside: both shown, dissolve weights sum to one, lengths between the two sides'
    f = s.evaluate(0.5 * (t0 + t1))
    assert 0 < f.w < 1 and f.a_time is not None and f.b_time is not None and f.phase == "morph"
    assert f.characters[0].weight + f.characters[1].weight == pytest.approx(1.0)
    lo = np.minimum(s.meta.length[0], s.meta.length[1])
    hi = np.maximum(s.meta.length[0], s.meta.length[1])
    assert np.all(f.bone_length[1:] >= lo[1:] - 1e-9) and np.all(f.bone_length[1:] <= hi[1:] + 1e-9)
    assert np.allclose(f.world_rot.shape, (M, 4)) and np.allclose(f.world_pos, f.world[:, :3, 3])


def test_session_from_files_loads_what_the_scene_names(demo):
    from morphplayer.player import session_from_files
    d = demo_path().parent
    s = session_from_files(str(d / "dog.glb#Walk"), str(d / "human.glb#Walk"), d / "dog_to_human.map.json",
                           transition=TransitionSettings(length=1.5))
    for c, ref in ((s.a, demo.a), (s.b, demo.b)):
        assert c.mesh is not None   # a glTF motion brings its own mesh
        assert c.motion.skeleton.names == ref.motion.skeleton.names
        assert np.array_equal(c.motion.local_rot, ref.motion.local_rot)
    t0, t1 = s.window
    assert t1 - t0 == pytest.approx(1.5)


def test_settings_change_between_two_frames(demo):
    s = load_session(demo_path())
    t0, _ = s.window
    f1 = s.evaluate(t0 + 0.75)
    s.set_transition(length=0.5)
    assert s.window[1] - s.window[0] == pytest.approx(0.5)
    f2 = s.evaluate(t0 + 0.75)
    assert f2.w != f1.w
    s.set_transition(curve="linear", at=(10, 20))
    assert s.plan.a_start == pytest.approx(10 / s.a.motion.fps) and s.plan.b_start == pytest.approx(20 / s.b.motion.fps)
    assert s.weight_at(s.window[0] + 0.25) == pytest.approx(0.5)
    # bad values raise and change nothing
    before = (s.settings, s.plan)
    for bad in (dict(length=-1.0), dict(curve="bounce"), dict(at=(1e6, 0)), dict(at="12")):
        with pytest.raises(ValueError):
            s.set_transition(**bad)
        assert (s.settings, s.plan) == before
    s.set_transition(at="auto", length=1.0, time_warp=True)
    assert s.plan.periods is not None and all(p > 0 for p in s.plan.periods)
    f = s.evaluate(s.window[0] + 0.5)
    assert 0 < f.w < 1


def test_twist_and_map_intents(demo):
    s = load_session(demo_path())
    at = (s.plan.a_start, s.plan.b_start)
    mid = 0.5 * sum(s.window)
    ref = s.evaluate(mid)
    tgt = s.mapping.pairs[5][1]  # a joint of the map's target side
    s.set_twist(tgt, 30.0)
    assert s.mapping.twist[tgt] == 30.0
    assert (s.plan.a_start, s.plan.b_start) == at  # frames kept
    assert np.abs(s.evaluate(mid).world - ref.world).max() > 1e-6
    s.set_twist(tgt, 0.0)
    assert tgt not in s.mapping.twist
    assert np.abs(s.evaluate(mid).world - ref.world).max() < 1e-9
    from morphplayer.core.correspondence import Mapping, MappingError
    old_meta = s.meta
    with pytest.raises(MappingError):
        s.set_map(Mapping((("NoSuchJoint", "Hips"),)))
    assert s.meta is old_meta
    # a map read the other way round (B -> A) works too
    rev = s.mapping.reversed()
    s.set_map(rev)
    assert s.a_side == "target"
    f = s.evaluate(0.2)
    assert f.w == 0.0


def test_clock_intents(demo):
    s = demo
    s.set_loop(True)
    s.seek(-3)
    assert s.time == 0.0
    s.advance(1.0)
    assert s.time == 0.0  # paused
    s.play()
    s.set_speed(2.0)
    s.advance(0.25)
    assert s.time == pytest.approx(0.5)
    s.advance(s.duration)  # wraps
    assert 0 <= s.time < s.duration
    s.set_loop(False)
    s.advance(10 * s.duration)
    assert s.time == s.duration and not s.playing
    s.step(-3)
    assert s.time == pytest.approx(round(s.duration * s.fps - 3) / s.fps)
    with pytest.raises(ValueError):
        s.set_speed(0)
    s.pause()
    s.seek(1.0)
    assert s.evaluate().time == 1.0


def test_batch_equals_single(demo):
    s = demo
    rng = np.random.default_rng(1)
    for N in (3, 40):
        times = rng.uniform(0, s.duration, N)
        times[0] = 0.5 * sum(s.window)
        fb = s.evaluate_batch(times)
        assert fb.characters[0].skin.shape == (N, len(s.a.mesh.skeleton.names), 4, 4)
        tol = 1e-9 if N <= 8 else 5e-5
        size = max(s.a.motion.skeleton.size(), s.b.motion.skeleton.size())
        for k in (0, 1, N - 1):
            f = s.evaluate(times[k])
            assert fb.w[k] == pytest.approx(f.w)
            assert np.abs(fb.world[k] - f.world).max() < tol * size
            for c in range(2):
                assert np.abs(fb.characters[c].skin[k] - f.characters[c].skin).max() < tol * size
            assert (np.isnan(fb.a_time[k]) == (f.a_time is None)) and (np.isnan(fb.b_time[k]) == (f.b_time is None))
    # reusing an earlier batch's arrays gives the same numbers as fresh ones
    times = rng.uniform(0, s.duration, 40)
    fresh = s.evaluate_batch(times)
    world = fresh.world.copy()
    again = s.evaluate_batch(times[::-1].copy(), out=fb)
    again = s.evaluate_batch(times, out=again)
    assert again.characters[0].skin is fb.characters[0].skin or np.shares_memory(again.characters[0].skin, fb.characters[0].skin)
    for c in range(2):
        assert np.array_equal(again.characters[c].skin, fresh.characters[c].skin)
    assert np.array_equal(again.world, world) and np.array_equal(again.bone_length, fresh.bone_length)


def test_bvh_pair_without_meshes():
    from morphplayer.io.bvh import read_bvh
    w, r = read_bvh(data_file("bvh/02_01.bvh")), read_bvh(data_file("bvh/02_03.bvh"))
    from morphplayer.core.correspondence import identity_mapping
    ca, cb = Character(w), Character(r)
    assert not ca.loop and not cb.loop  # captured clips starting in a T-pose
    s = Session(ca, cb, identity_mapping(w.skeleton), TransitionSettings(at=(100, 30), length=0.5))
    f = s.evaluate(0.5)
    assert f.characters[0].skin.shape == (31, 4, 4)
    # no mesh: the rest pose is the bind pose, so skinning is world @ inv(rest world)
    lr, rp, lp = w.sample(np.array([0.5]))
    wr, wp = fk(w.skeleton, lr, rp, lp)
    from morphplayer.core.skinning import world_affine
    ib = np.linalg.inv(world_affine(*w.skeleton.rest_world()))
    assert np.abs(f.characters[0].skin - skinning_matrices(wr[0], wp[0], ib)).max() < 1e-6 * w.skeleton.size()
    assert s.duration == pytest.approx(s.plan.end + r.duration - s.plan.b_end)
    with pytest.raises(ValueError, match="longer than"):
        s.set_transition(length=5.0)


def test_looks_like_loop():
    from morphplayer.io.bvh import read_bvh
    w = read_bvh(data_file("bvh/02_01.bvh"))
    assert not looks_like_loop(w)
    cyc = w.slice(1, 101)
    lr = np.concatenate([cyc.local_rot, cyc.local_rot[:1]])
    rp = np.concatenate([cyc.root_pos, cyc.root_pos[:1]])
    from morphplayer.core.motion import Motion
    assert looks_like_loop(Motion(w.skeleton, w.fps, lr, rp))


def _walk_pairs_mh_cmu():
    """MakeHuman MHX names -> CMU (written from the corpus labels)."""
    pairs = [("Root", "Hips"), ("Spine1", "LowerBack"), ("Spine2", "Spine"), ("Spine3", "Spine1"),
             ("Neck", "Neck"), ("Head", "Head")]
    for s, t in (("L", "Left"), ("R", "Right")):
        pairs += [(f"Clavicle_{s}", f"{t}Shoulder"), (f"UpArm_{s}", f"{t}Arm"), (f"LoArm_{s}", f"{t}ForeArm"),
                  (f"Hand_{s}", f"{t}Hand"), (f"UpLeg_{s}", f"{t}UpLeg"), (f"LoLeg_{s}", f"{t}Leg"),
                  (f"Foot_{s}", f"{t}Foot"), (f"Toe_{s}", f"{t}ToeBase")]
    return pairs


def test_b_ends_on_a_floor_at_another_height():
    """MakeHuman's BVH (Z up, decimetres) has its root at the origin and its feet
    0.9 m below; CMU's feet are at 0.  Morphing one into the other, B's clip is
    put on A's floor: after the window B's lowest point per frame has the median
    A's has before it (B stood 0.96 m in the air, 59% of its height)."""
    from morphplayer.core.correspondence import Mapping
    from morphplayer.core.retarget import lowest_points
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session, TransitionSettings
    a = load_character(str(data_file("corpus/files/makehuman_mhx_walk1.bvh")), key="a")
    b = load_character(str(data_file("bvh/cmu_12_01_walk.bvh")), key="b")
    s = Session(a, b, Mapping(tuple(_walk_pairs_mh_cmu())), TransitionSettings("auto", 0.3))
    t0, t1 = s.window

    def lows(ts):
        out = []
        for t in ts:
            f = s.evaluate(float(t))
            out.append(lowest_points(s.meta.skeleton, f.world_rot[None], f.world_pos[None])[0])
        return np.array(out)
    before = lows(np.linspace(0.0, t0, 8))
    after = lows(np.linspace(t1 + 0.01, s.duration, 40))
    gap = abs(np.median(after) - np.median(before))
    assert np.median(before) < -0.8                 # A's floor is where its file has it
    assert gap < 0.05 * b.motion.skeleton.height(), gap
