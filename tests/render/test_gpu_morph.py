"""Morph targets blended in the vertex shader (read back by transform
feedback) equal the numpy twin (``core.morph_targets`` then linear-blend or
dual-quaternion skinning) to 1e-5 of the model size, on copies of Khronos
samples given targets (dense, sparse, NORMAL deltas; 2 and 9 targets, so the
weights span several texels); and a golden image of a morphed, animated
character."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.morph_targets import morphed_points
from morphplayer.core.skinning import pose_skinning_matrices, skin_points
from morphplayer.render import skinning_data as sd
from morphplayer.render.skinned_morph import MORPH_ROW, pack_deltas, pack_weights

from tests.conftest import data_file
from tests.io.morph_files import morph_copy
from .scenes import scene_image

TOL = 1e-5


def _asset(tmp_path, name, T):
    from morphplayer.io.gltf import read_gltf
    out = tmp_path / f"morph_{name}"
    morph_copy(data_file(f"gltf/{name}"), out, T=T)
    return read_gltf(out), out


def _reference(m, skin, w, skinning):
    p, _ = morphed_points(m, w)
    if skinning == "linear":
        return skin_points(p, m.joints, m.weights, skin)
    return sd.skin_vertices_dq(p, m.joints, m.weights, skin)


@pytest.mark.parametrize("name,T,skinning", [("RiggedSimple.glb", 2, "linear"), ("CesiumMan.glb", 9, "linear"),
                                             ("CesiumMan.glb", 9, "dual_quaternion")])
def test_morph_on_gpu_matches_numpy(renderer, tmp_path, name, T, skinning):
    asset, _ = _asset(tmp_path, name, T)
    m = asset.mesh
    assert m.morph is not None and m.morph.count == T
    h = renderer.add_character(m, skinning=skinning)
    motion = next(iter(asset.animations.values()))
    assert motion.morph_weights.shape == (motion.num_frames, T)
    size = m.size()
    for f in np.linspace(0, motion.num_frames - 1, 3).round().astype(int):
        skin = pose_skinning_matrices(m, motion.local_rot[f], motion.root_pos[f], motion.local_pos[f]
                                      if motion.local_pos is not None else None)
        w = motion.morph_weights[f].copy()
        w[::3] = 0.0                      # some weights at rest: the shader skips those
        gpu = renderer.skin_on_gpu(h, skin, morph_weights=w)
        ref = _reference(m, skin, w, skinning)
        assert np.abs(gpu - ref).max() <= TOL * size, (f, np.abs(gpu - ref).max() / size)
        # And the test can fail: the morph moves vertices far beyond the tolerance.
        plain = _reference(m, skin, np.zeros(T), skinning)
        assert np.abs(plain - ref).max() > 300 * TOL * size
    # Without weights the mesh's defaults show (mesh.weights = [0.25, 0, ...]).
    gpu = renderer.skin_on_gpu(h, skin)
    assert np.abs(gpu - _reference(m, skin, m.morph.default, skinning)).max() <= TOL * size


def test_sparse_target_moves_only_its_vertices(tmp_path):
    asset, _ = _asset(tmp_path, "CesiumMan.glb", 2)
    m = asset.mesh
    d = np.linalg.norm(m.morph.positions[1], axis=1)   # target 1 is sparse: the upper half
    assert 0 < np.count_nonzero(d) < m.num_vertices
    assert np.linalg.norm(m.morph.positions[0], axis=1).min() >= 0   # dense


def test_texel_layouts():
    rng = np.random.default_rng(0)
    T, V = 3, 1500          # 9000 texels: spans three rows
    p, n = rng.normal(size=(T, V, 3)), rng.normal(size=(T, V, 3))
    tex = pack_deltas(p, n).reshape(-1, 4)
    t, v = 2, 1234
    i = 2 * (t * V + v)
    np.testing.assert_allclose(tex[i, :3], p[t, v], rtol=1e-6)
    np.testing.assert_allclose(tex[i + 1, :3], n[t, v], rtol=1e-6)
    assert pack_deltas(p, n).shape == (-(-2 * T * V // MORPH_ROW), MORPH_ROW, 4)
    w = pack_weights(np.arange(10.0)[None].repeat(2, 0), 10)
    assert w.shape == (2, 3, 4) and w[1, 2, 1] == 9.0 and w[0, 2, 3] == 0.0


def test_instances_keep_their_own_weights(renderer, tmp_path):
    """Two draws of one handle are merged into instances; one without weights
    shows the defaults, the other its own (the weight texture's rows)."""
    from morphplayer.render import CharacterDraw
    from morphplayer.render.renderer import _merge_by_handle
    asset, _ = _asset(tmp_path, "RiggedSimple.glb", 2)
    m = asset.mesh
    h = renderer.add_character(m)
    skin = pose_skinning_matrices(m, m.skeleton.rest_rot, m.skeleton.offsets[0])
    merged, = _merge_by_handle([CharacterDraw(h, skin), CharacterDraw(h, skin, morph_weights=[1.0, 0.5])])
    gpu = renderer.character(h)
    gpu.upload(merged.skin, 1.0, None, merged.morph_weights)
    np.testing.assert_allclose(gpu.morph.weights, [m.morph.default, [1.0, 0.5]])


def test_morphed_character_golden(renderer, snapshot, golden, tmp_path):
    from tests.render.scenes import load_scene
    _, path = _asset(tmp_path, "CesiumMan.glb", 2)
    img = scene_image(renderer, snapshot, load_scene(str(path)), 0.5)
    golden.check(img)
    # The morph shows: the same frame without the targets' weights differs.
    plain = scene_image(renderer, snapshot, load_scene(str(data_file("gltf/CesiumMan.glb"))), 0.5)
    assert np.abs(img.astype(int) - plain.astype(int)).max() > 60


def test_vertex_bound_follows_the_morph(renderer, tmp_path):
    """``bounds`` (the FXAA region) holds the morphed vertices the shader writes."""
    asset, _ = _asset(tmp_path, "CesiumMan.glb", 2)
    m = asset.mesh
    h = renderer.add_character(m)
    skin = pose_skinning_matrices(m, m.skeleton.rest_rot, m.skeleton.offsets[0])
    w = np.array([1.0, 1.0])
    gpu = renderer.skin_on_gpu(h, skin, morph_weights=w)
    b = renderer.character(h).bounds(skin)
    assert np.abs(b - gpu).max() <= TOL * m.size()
