"""Animated scale channels of glTF joints are applied (FK, skinning, the player).

Files are built with the small pygltflib rig of ``test_gltf`` and an animated
``scale`` channel; the skinned vertices are compared with glTF's own formula
``sum_k w_k G_j IBM_j v`` on node matrices ``T R S`` computed independently
(scipy rotations, the scale interpolated by hand).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from morphplayer.core.fk import fk
from morphplayer.core.skinning import pose_skinning_matrices, skin_vertices
from morphplayer.io.gltf import GltfWarning, read_gltf
from tests.render.scenes import frames_from_scene
from morphplayer.io.clip_scene import Scene, SceneCharacter
from tests.conftest import data_file
from tests.io.test_gltf import Rig, gltf_skin, node_worlds


def _lerp(a, b, u):
    return ((1 - u) * np.asarray(a, float) + u * np.asarray(b, float)).tolist()


@pytest.mark.parametrize("rest", [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
def test_animated_non_uniform_scale_skins_like_gltf(tmp_path, rest):
    rig = Rig(hip={"s": rest})
    s0, s1 = rest, [1.5 * rest[0], 0.5 * rest[1], 2.0 * rest[2]]
    tip0, tip1 = [1.0, 1.0, 1.0], [0.7, 1.3, 0.7]
    rots = Rotation.from_euler("xz", [[0, 0], [50, 30]], degrees=True)
    rig.animate(1, "scale", [0.0, 1.0], [s0, s1], name="Grow")
    rig.animate(1, "rotation", [0.0, 1.0], rots.as_quat(), new=False)
    rig.animate(2, "scale", [0.0, 1.0], [tip0, tip1], new=False)
    path = rig.save_glb(tmp_path / "scaled.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("error", GltfWarning)     # nothing is approximated or ignored any more
        a = read_gltf(path, fps=4)
    m = a.animations["Grow"]
    assert m.local_scale is not None and m.local_scale.shape == (5, 2, 3)
    np.testing.assert_allclose(m.local_scale[-1, 0], np.divide(s1, rest[0]), atol=1e-6)
    blob = bytes(rig.blob)
    size = a.mesh.size()
    for f in range(5):
        u = f / 4
        r = Slerp([0, 1], rots)(u).as_quat().tolist()
        want = gltf_skin(rig.g, blob, node_worlds(rig.g, {1: {"rotation": r, "scale": _lerp(s0, s1, u)},
                                                          2: {"scale": _lerp(tip0, tip1, u)}}))
        S = pose_skinning_matrices(a.mesh, m.local_rot[f], m.root_pos[f], m.local_pos, local_scale=m.local_scale[f])
        np.testing.assert_allclose(skin_vertices(a.mesh, S), want, atol=1e-5 * size)
    # The joint positions follow too (Tip sits at Hip's scaled offset).
    W = node_worlds(rig.g, {1: {"rotation": r, "scale": s1}, 2: {"scale": tip1}})
    wp = fk(a.skeleton, m.local_rot[-1], m.root_pos[-1], local_scale=m.local_scale[-1])[1]
    np.testing.assert_allclose(wp[1], W[2][:3, 3], atol=1e-5 * size)


def test_animated_scale_above_the_skeleton_is_folded_into_the_root(tmp_path):
    """The Armature node (not a joint) grows 1 -> 2.5 while the Hip turns."""
    rig = Rig(anc={"s": [0.5, 0.5, 0.5]})
    rots = Rotation.from_euler("x", [[0], [40]], degrees=True)
    rig.animate(0, "scale", [0.0, 1.0], [[0.5] * 3, [1.25] * 3], name="Grow")
    rig.animate(1, "rotation", [0.0, 1.0], rots.as_quat(), new=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GltfWarning)
        a = read_gltf(rig.save_glb(tmp_path / "anc.glb"), fps=4)
    m = a.animations["Grow"]
    np.testing.assert_allclose(m.local_scale[:, 0], np.linspace(1.0, 2.5, 5)[:, None].repeat(3, 1), atol=1e-6)
    np.testing.assert_allclose(m.local_scale[:, 1], 1.0)
    blob, size = bytes(rig.blob), a.mesh.size()
    for f in range(5):
        u = f / 4
        r = Slerp([0, 1], rots)(u).as_quat().tolist()
        want = gltf_skin(rig.g, blob, node_worlds(rig.g, {0: {"scale": [0.5 + 0.75 * u] * 3}, 1: {"rotation": r}}))
        S = pose_skinning_matrices(a.mesh, m.local_rot[f], m.root_pos[f], local_scale=m.local_scale[f])
        np.testing.assert_allclose(skin_vertices(a.mesh, S), want, atol=1e-5 * size * 2.5)


def test_player_scene_skins_with_the_scale(tmp_path):
    rig = Rig()
    rig.animate(1, "scale", [0.0, 1.0], [[1, 1, 1], [0.5, 0.5, 0.5]], name="Shrink")
    a = read_gltf(rig.save_glb(tmp_path / "s.glb"), fps=4)
    m = a.animations["Shrink"]
    c = SceneCharacter("a", m, a.mesh, np.arange(a.skeleton.num_joints))
    fr = frames_from_scene(Scene(tmp_path / "s.glb", [c]), [0.5])[0]
    want = pose_skinning_matrices(a.mesh, m.local_rot[2], m.root_pos[2], local_scale=m.local_scale[2])
    np.testing.assert_allclose(fr.characters[0].skin, want, atol=1e-12)
    # Half way, the Hip's frame is scaled by 0.75: its vertices sit 0.75 as far from the joint.
    p = skin_vertices(a.mesh, want)
    p0 = skin_vertices(a.mesh, pose_skinning_matrices(a.mesh, m.local_rot[0], m.root_pos[0]))
    hip = fk(a.skeleton, m.local_rot[0], m.root_pos[0])[1][0]
    np.testing.assert_allclose(p - hip, 0.75 * (p0 - hip), atol=1e-6)


def test_constant_scale_channel_keeps_the_rigid_path(tmp_path):
    rig = Rig()
    rig.animate(1, "scale", [0.0, 1.0], [[1, 1, 1], [1, 1, 1]])
    a = read_gltf(rig.save_glb(tmp_path / "c.glb"), fps=4)
    assert a.animations["animation0"].local_scale is None


def test_godot_robot_gun_scale_is_applied():
    p = data_file("corpus/files/godot_platformer_robot.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("error", GltfWarning)
        a = read_gltf(p)
    sh = a.animations["shooting"]
    assert sh.local_scale is not None
    dev = np.abs(sh.local_scale - 1.0).max(axis=(0, 2))
    assert 0.25 < dev.max() < 0.35            # the gun scales by 30%
    assert np.count_nonzero(dev > 1e-6) >= 1
    # Clips that scale nothing stay on the rigid path.
    assert any(m.local_scale is None for m in a.animations.values())
