"""GPU skinning (the vertex shader, read back by transform feedback) equals
the numpy reference to 1e-5 of the model size."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.fk import fk
from morphplayer.core.skinning import skin_vertices, skinning_matrices
from morphplayer.render import skinning_data as sd
from morphplayer.resources import assets_dir

from tests.conftest import data_file
from .meshes import bending_cylinder, cylinder_skin

TOL = 1e-5


def test_cylinder_linear_matches_numpy(renderer):
    m = bending_cylinder()
    h = renderer.add_character(m)
    for bend, twist in ((0, 0), (60, 30), (-120, 80), (170, -45)):
        skin = cylinder_skin(m, bend, root=(0.3, -0.2, 1.0), twist_deg=twist)
        gpu = renderer.skin_on_gpu(h, skin)
        ref = skin_vertices(m, skin)
        assert np.abs(gpu - ref).max() <= TOL * m.size(), (bend, twist)
    # And the test can fail: a pose that differs by one degree is far off.
    other = skin_vertices(m, cylinder_skin(m, 171, root=(0.3, -0.2, 1.0), twist_deg=-45))
    assert np.abs(gpu - other).max() > 100 * TOL * m.size()


def test_cylinder_dual_quaternion_matches_numpy(renderer):
    m = bending_cylinder()
    h = renderer.add_character(m, skinning="dual_quaternion")
    skin = cylinder_skin(m, 90, root=(0.0, 0.5, 0.0), twist_deg=120)
    gpu = renderer.skin_on_gpu(h, skin)
    ref = sd.skin_vertices_dq(m.positions, m.joints, m.weights, skin)
    assert np.abs(gpu - ref).max() <= TOL * m.size()
    # DQ differs from linear blending where weights mix (no candy-wrapper
    # collapse): the middle ring keeps its radius under a 120-degree twist.
    lin = skin_vertices(m, skin)
    assert np.abs(lin - ref).max() > 0.02 * m.size()
    ring = np.abs(m.positions[:, 1] - 1.0) < 1e-6
    centre = ref[ring].mean(0)
    r_dq = np.linalg.norm(ref[ring] - centre, axis=1).mean()
    r_lin = np.linalg.norm(lin[ring] - lin[ring].mean(0), axis=1).mean()
    assert r_dq == pytest.approx(0.25, rel=0.02) and r_lin < 0.9 * 0.25


def test_dual_quaternion_equals_linear_for_rigid_vertices(renderer):
    m = bending_cylinder()
    h = renderer.add_character(m, skinning="dual_quaternion")
    skin = cylinder_skin(m, 45, twist_deg=10)
    gpu = renderer.skin_on_gpu(h, skin)
    lin = skin_vertices(m, skin)
    rigid = m.weights.max(1) > 1 - 1e-9
    assert np.abs(gpu[rigid] - lin[rigid]).max() <= TOL * m.size()


@pytest.mark.parametrize("skinning", ["linear", "dual_quaternion"])
def test_bone_stretch_moves_child_end(renderer, skinning):
    """Stretch of the lower bone by 1.5 about its joint: the lower half's
    vertices move along the bone by 0.5 x their height; GPU = numpy."""
    m = bending_cylinder()
    h = renderer.add_character(m, skinning=skinning)
    skin = cylinder_skin(m, 0)
    stretch = sd.bone_stretch(m.skeleton, np.array([1.5, 1.0, 1.0]))
    gpu = renderer.skin_on_gpu(h, skin, stretch)
    eff = sd.apply_stretch(skin[None], sd.bind_matrices(m.inverse_bind), stretch[None])[0]
    ref = skin_vertices(m, eff) if skinning == "linear" else sd.skin_vertices_dq(m.positions, m.joints, m.weights, eff)
    assert np.abs(gpu - ref).max() <= TOL * m.size()
    base_only = m.weights[:, 0] > 1 - 1e-9
    np.testing.assert_allclose(gpu[base_only, 1], 1.5 * m.positions[base_only, 1], atol=1e-5)
    np.testing.assert_allclose(gpu[base_only][:, [0, 2]], m.positions[base_only][:, [0, 2]], atol=1e-5)


def _gltf_frames(name):
    from morphplayer.io.gltf import read_gltf
    asset = read_gltf(data_file(f"gltf/{name}"))
    return asset


@pytest.mark.parametrize("name", ["Fox.glb", "CesiumMan.glb"])
def test_gltf_meshes_match_numpy(renderer, name):
    asset = _gltf_frames(name)
    m = asset.mesh
    h = renderer.add_character(m)
    checked = 0
    for motion in asset.animations.values():
        jm = np.array([motion.skeleton.index[n] for n in m.skeleton.names])
        for f in np.linspace(0, motion.num_frames - 1, 4).round().astype(int):
            wr, wp = fk(motion.skeleton, motion.local_rot[f], motion.root_pos[f],
                        None if motion.local_pos is None else motion.local_pos[f])
            skin = skinning_matrices(wr[jm], wp[jm], m.inverse_bind)
            gpu = renderer.skin_on_gpu(h, skin)
            ref = skin_vertices(m, skin)
            err = np.abs(gpu - ref).max() / m.size()
            assert err <= TOL, (motion.name, f, err)
            checked += 1
    assert checked >= 4


def test_builtin_characters_match_numpy(renderer):
    assets = assets_dir()
    files = [p for p in (assets / "dog.glb", assets / "human.glb") if p.exists()]
    if not files:
        pytest.skip("built-in characters (assets/*.glb) not generated yet")
    from morphplayer.io.gltf import read_gltf
    for p in files:
        asset = read_gltf(p)
        m = asset.mesh
        h = renderer.add_character(m)
        motion = next(iter(asset.animations.values()))
        jm = np.array([motion.skeleton.index[n] for n in m.skeleton.names])
        for f in np.linspace(0, motion.num_frames - 1, 3).round().astype(int):
            wr, wp = fk(motion.skeleton, motion.local_rot[f], motion.root_pos[f],
                        None if motion.local_pos is None else motion.local_pos[f])
            skin = skinning_matrices(wr[jm], wp[jm], m.inverse_bind)
            err = np.abs(renderer.skin_on_gpu(h, skin) - skin_vertices(m, skin)).max() / m.size()
            assert err <= TOL, (p.name, f, err)


def test_pose_uploaded_only_when_it_changes(renderer, monkeypatch):
    m = bending_cylinder()
    h = renderer.add_character(m)
    gpu = renderer.character(h)
    writes = []
    orig = gpu.joint_tex.write
    monkeypatch.setattr(gpu.joint_tex, "write", lambda *a, **k: (writes.append(1), orig(*a, **k)))
    skin = cylinder_skin(m, 30)
    gpu.upload(skin)
    gpu.upload(skin.copy())            # same pose: no texture write
    assert len(writes) == 1
    gpu.upload(cylinder_skin(m, 31))
    assert len(writes) == 2
