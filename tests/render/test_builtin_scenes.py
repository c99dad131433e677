"""The built-in scenes (assets/scenes/: the paper's results) as goldens, plus the
shark alone, and checks that each scene shows what it says."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.errors import InputError
from tests.render.scenes import load_scene
from morphplayer.resources import builtin_scenes

from .scenes import asset, scene_image

NEEDS_MANY = "needs one source joint driving several target joints (branch many)"


def _scene(name):
    path = builtin_scenes().get(name)
    if path is None:
        pytest.skip(f"built-in scene {name} not generated yet")
    return path


def _load(name):
    """The scene, or a skip where this build refuses one source joint driving
    several target joints (the shark's tail driving both legs)."""
    try:
        return load_scene(_scene(name))
    except InputError as e:
        if "one-to-many" in e.message:
            pytest.skip(NEEDS_MANY)
        raise


def test_builtin_shark(renderer, snapshot, golden):
    scene = load_scene(f"{asset('shark.glb')}#Swim")
    golden.check(scene_image(renderer, snapshot, scene, 0.6))


@pytest.mark.parametrize("name, t", [("dog-on-man", 1.0), ("shark-on-man", 0.6), ("man-on-shark", 1.0)])
def test_builtin_retarget_scene(renderer, snapshot, golden, name, t):
    """A figure beside the other playing its clip retargeted: both drawn with meshes."""
    scene = _load(name)
    assert len(scene.characters) == 2 and all(c.mesh is not None for c in scene.characters)
    a, b = scene.characters
    assert b.motion.num_frames == a.motion.num_frames and b.motion.fps == a.motion.fps
    golden.check(scene_image(renderer, snapshot, scene, t))


def test_dog_to_man_scene_is_the_default_morph(renderer, snapshot, golden):
    """The morph scene, halfway through its window, through the player Session
    (as ``morphplayer render`` and ``demo`` draw it)."""
    from morphplayer.io.scene import read_scene
    from morphplayer.player.scene import load_session
    from morphplayer.render.scene import bind_handles, scene_camera
    from morphplayer.render.session_frames import measure_session, session_frame
    from morphplayer.resources import asset_path
    path = _scene("dog-to-man")
    same = read_scene(asset_path("demo.scene.json"))
    spec = read_scene(path)
    assert spec.characters == same.characters and spec.map == same.map and spec.transition == same.transition
    s = load_session(path)
    start, end = s.window
    t = 0.5 * (start + end)
    ground, scale = measure_session(s)
    handles = {k: renderer.add_character(c.mesh) for k, c in zip("ab", s.characters)}
    cam_frames = [session_frame(s, u, None, ground, scale) for u in np.linspace(0.0, s.duration, 13)]
    rig = scene_camera(load_scene(path), 16 / 9, cam_frames)
    f = bind_handles(session_frame(s, t, None, ground, scale), handles)
    assert len(f.characters) == 2
    golden.check(snapshot(renderer, f, rig.at(f.follow)))


def _body_axis(motion, names):
    """Unit direction, per frame, from the first named joint to the last (world)."""
    from morphplayer.core.fk import motion_fk
    _, wp = motion_fk(motion)
    sk = motion.skeleton
    d = wp[:, sk.joint(names[-1])] - wp[:, sk.joint(names[0])]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_dog_on_man_walks_on_all_fours():
    """The dog's walk on the man: his spine lies near horizontal, as the dog's does."""
    man = _load("dog-on-man").characters[1].motion
    up = _body_axis(man, ["Hips", "Neck"])
    assert np.median(np.abs(up[:, 1])) < 0.5


@pytest.mark.parametrize("name", ["dog-on-man", "shark-on-man", "man-on-shark"])
def test_retargeted_joints_turn_as_their_partners(name):
    """The paper's transfer, exactly: a target joint driven by one source joint
    turns in the world, from frame 0, by what its partner turns (the shark's
    tail joints each drive two legs; the man's two legs share the shark's tail,
    which gets their average, so those pairs are left out).  The scene
    retargets as the command does, joint limits and foot contacts on: the
    limbs they may hold or plant (knees and elbows; legs and arms, the body
    reading's limbs), and the joints below them, are left out too."""
    import json
    from morphplayer.core.fk import motion_fk
    from morphplayer.core.quat import qangle, qconj, qmul
    from morphplayer.io.scene import read_scene
    scene = _load(name)
    src, tgt = (c.motion for c in scene.characters)
    pairs = json.loads(read_scene(_scene(name)).characters["b"].retarget[2].read_text())["pairs"]
    shared = {b for _, b in pairs if sum(t == b for _, t in pairs) > 1}
    from morphplayer.core.body_labels import label_body
    from morphplayer.core.joint_limits_derive import hinge_joints
    T = tgt.skeleton
    held = set(hinge_joints(T)) | {j for j, lm in enumerate(label_body(T).limb) if lm >= 0}
    below_held = set()   # held joints and their descendants
    for j in range(T.num_joints):
        a = j
        while a >= 0 and a not in held:
            a = int(T.parents[a])
        if a >= 0:
            below_held.add(j)
    wrs, _ = motion_fk(src)
    wrt, _ = motion_fk(tgt)
    checked = 0
    for a, b in pairs:
        if b in shared or T.joint(b) in below_held:
            continue
        i, j = src.skeleton.joint(a), tgt.skeleton.joint(b)
        turn_s = qmul(wrs[:, i], qconj(wrs[:1, i]))
        turn_t = qmul(wrt[:, j], qconj(wrt[:1, j]))
        assert qangle(turn_s, turn_t).max() < 1e-5, f"{a} -> {b}"
        checked += 1
    assert checked >= 3
