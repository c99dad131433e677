"""Golden images (EGL / llvmpipe, 320x180, 4x MSAA), and proof that the
tolerance catches a one-joint pose error and a wrong colour."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from morphplayer.core.motion import Motion
from morphplayer.core.quat import qmul
from morphplayer.render import Camera, CharacterDraw, Frame, SkeletonDraw
from morphplayer.render.golden import compare_images
from tests.render.scenes import load_scene

from tests.conftest import data_file
from .meshes import axis_angle, bending_cylinder, cylinder_skin
from .scenes import asset, scene_image


def _rotate_joint(scene, joint: str, deg: float, axis=(1.0, 0.0, 0.0)):
    """The scene with one joint of character a rotated by ``deg`` at every frame."""
    c = scene.characters[0]
    m = c.motion
    j = m.skeleton.joint(joint)
    lr = m.local_rot.copy()
    lr[:, j] = qmul(lr[:, j], axis_angle(axis, deg))
    c.motion = Motion(m.skeleton, m.fps, lr, m.root_pos, m.local_pos, m.name)
    return scene


# ------------------------------------------------------------------ goldens
def test_fox_walk(renderer, snapshot, golden):
    scene = load_scene(f"{data_file('gltf/Fox.glb')}#Walk")
    golden.check(scene_image(renderer, snapshot, scene, 0.3))


def test_cesium_man(renderer, snapshot, golden):
    scene = load_scene(str(data_file("gltf/CesiumMan.glb")))
    golden.check(scene_image(renderer, snapshot, scene, 0.5))


@pytest.mark.parametrize("name", ["human", "dog"])
def test_builtin_character(renderer, snapshot, golden, name):
    scene = load_scene(f"{asset(name + '.glb')}#Walk")
    golden.check(scene_image(renderer, snapshot, scene, 1.0))


def test_bvh_skeleton(renderer, snapshot, golden):
    scene = load_scene(str(data_file("bvh/02_01.bvh")))
    golden.check(scene_image(renderer, snapshot, scene, 1.0))


def test_demo_scene_side_by_side(renderer, snapshot, golden):
    scene = load_scene(asset("demo.scene.json"))
    golden.check(scene_image(renderer, snapshot, scene, 1.5))


@pytest.mark.parametrize("w", [0.0, 0.5, 1.0])
def test_morph_dog_to_human(renderer, snapshot, golden, w):
    """The demo's morph through the player Session: the meta-mesh at w = 0
    (the dog), 0.5 (both dithered, one-side parts shrunk halfway) and 1 (the
    human), framed as ``morphplayer render`` frames it."""
    from morphplayer.player.scene import load_session
    from morphplayer.render.scene import bind_handles, scene_camera
    from morphplayer.render.session_frames import measure_session, session_frame
    path = asset("demo.scene.json")
    s = load_session(path)
    start, end = s.window
    t = {0.0: 0.5 * start, 0.5: 0.5 * (start + end), 1.0: min(end + 0.5, s.duration)}[w]
    assert s.weight_at(t) == pytest.approx(w, abs=1e-9)
    ground, scale = measure_session(s)
    handles = {k: renderer.add_character(c.mesh) for k, c in zip("ab", s.characters)}
    cam_frames = [session_frame(s, u, None, ground, scale) for u in np.linspace(0.0, s.duration, 13)]
    rig = scene_camera(load_scene(path), 16 / 9, cam_frames)
    f = bind_handles(session_frame(s, t, None, ground, scale), handles)
    assert len(f.characters) == (2 if 0 < w < 1 else 1)
    golden.check(snapshot(renderer, f, rig.at(f.follow)))


def test_cylinders_linear_and_dual_quaternion(renderer, snapshot, golden):
    m = bending_cylinder()
    lin = renderer.add_character(m)
    dq = renderer.add_character(replace(m, base_color=np.array([0.25, 0.45, 0.8, 1.0])),
                                skinning="dual_quaternion")
    frame = Frame([CharacterDraw(lin, cylinder_skin(m, 70, root=(-0.7, 0, 0), twist_deg=100)),
                   CharacterDraw(dq, cylinder_skin(m, 70, root=(0.7, 0, 0), twist_deg=100))],
                  [SkeletonDraw(np.array([[-0.7, 0, 0], [-0.7, 1, 0]]), np.array([-1, 0]), xray=True)])
    cam = Camera.framing(np.array([-1.6, 0, -0.6]), np.array([1.6, 2.0, 0.6]), 16 / 9)
    golden.check(snapshot(renderer, frame, cam))


# ---------------------------------------------- the tolerance catches errors
def _baseline(renderer, snapshot, t=0.3):
    scene = load_scene(f"{data_file('gltf/Fox.glb')}#Walk")
    from tests.render.scenes import clip_camera
    return scene, clip_camera(scene, 16 / 9), scene_image(renderer, snapshot, scene, t)


def test_same_render_is_identical(renderer, snapshot):
    scene, cam, img = _baseline(renderer, snapshot)
    again = scene_image(renderer, snapshot, scene, 0.3)
    assert np.array_equal(img, again)          # llvmpipe is deterministic
    assert compare_images(again, img).ok


@pytest.mark.parametrize("joint,deg", [("b_LeftLeg01_015", 15.0), ("b_RightForeArm_07", 15.0), ("b_Head_05", 15.0), ("b_Tail02_013", 20.0)])
def test_one_joint_pose_error_fails(renderer, snapshot, joint, deg):
    scene, cam, img = _baseline(renderer, snapshot)
    _rotate_joint(scene, joint, deg)
    wrong = scene_image(renderer, snapshot, scene, 0.3)
    c = compare_images(wrong, img)
    assert not c.ok, c.message


@pytest.mark.parametrize("tint", [(1.0, 0.92, 0.92), (0.9, 0.9, 0.9), (0.92, 1.0, 1.0)])
def test_wrong_colour_fails(renderer, snapshot, tint):
    scene, cam, img = _baseline(renderer, snapshot)
    m = scene.characters[0].mesh
    scene.characters[0].mesh = replace(m, base_color=np.asarray(m.base_color) * np.array(tint + (1.0,)))
    wrong = scene_image(renderer, snapshot, scene, 0.3)
    c = compare_images(wrong, img)
    assert not c.ok, c.message


def test_builtin_dog_wrong_colour_and_pose_fail(renderer, snapshot):
    scene = load_scene(f"{asset('dog.glb')}#Walk")
    img = scene_image(renderer, snapshot, scene, 1.0)
    m = scene.characters[0].mesh
    scene.characters[0].mesh = replace(m, base_color=np.asarray(m.base_color) * np.array([1.0, 1.0, 0.85, 1.0]))
    assert not compare_images(scene_image(renderer, snapshot, scene, 1.0), img).ok
    scene.characters[0].mesh = m
    assert compare_images(scene_image(renderer, snapshot, scene, 1.0), img).ok
    _rotate_joint(scene, "FrontLeftUpper", 15.0, axis=(0.0, 0.0, 1.0))
    assert not compare_images(scene_image(renderer, snapshot, scene, 1.0), img).ok
