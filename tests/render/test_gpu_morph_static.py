"""Unskinned meshes play their morph targets too (issue 15): a glTF whose
meshes have no skin but have targets is drawn through the skinned path, each
node's vertices bound wholly to its own joint (``io.gltf_mesh.rigid_groups``).

On a copy of RiggedSimple with its skin taken away and targets added
(:mod:`tests.io.morph_files`): at rest and zero weights the drawn vertices
are the static mesh (the node's world transform, 1e-5 of the size); the
positions transform feedback reads back equal the numpy twin
(``core.morph_targets`` then skinning) to 1e-5 of the size and move with the
weights far beyond it; the player's frames carry the clip's weights."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.morph_targets import morphed_points
from morphplayer.core.skinning import pose_skinning_matrices, skin_points

from tests.conftest import data_file
from tests.io.morph_files import morph_copy, unskinned_copy

TOL = 1e-5
T = 3


@pytest.fixture
def files(tmp_path):
    plain = tmp_path / "static.glb"
    unskinned_copy(data_file("gltf/RiggedSimple.glb"), plain)
    morphed = tmp_path / "static_morph.glb"
    morph_copy(plain, morphed, T=T)
    return plain, morphed


def test_static_mesh_with_targets_loads_as_a_rigid_mesh(files):
    from morphplayer.io.gltf import read_gltf
    plain, morphed = read_gltf(files[0]), read_gltf(files[1])
    assert plain.mesh is None and len(plain.static_meshes) == 1   # no targets: as before
    m = morphed.mesh
    assert m is not None and m.morph is not None and m.morph.count == T
    assert np.all(m.weights[:, 0] == 1.0) and len(set(m.joints[:, 0].tolist())) == 1  # one joint, wholly
    motion = next(iter(morphed.animations.values()))
    assert motion.morph_weights is not None and motion.morph_weights.shape == (motion.num_frames, T)
    assert np.abs(motion.morph_weights - motion.morph_weights[:1]).max() > 0.1   # animated


def test_static_morph_on_gpu_matches_numpy_and_the_static_mesh(renderer, files):
    from morphplayer.io.gltf import read_gltf
    asset = read_gltf(files[1])
    m, static = asset.mesh, asset.static_meshes[0]
    size = m.size()
    h = renderer.add_character(m)
    rest = pose_skinning_matrices(m, m.skeleton.rest_rot, m.skeleton.offsets[0])
    gpu = renderer.skin_on_gpu(h, rest, morph_weights=np.zeros(T))
    assert np.abs(gpu - static.positions).max() <= TOL * size   # the node's world transform
    motion = next(iter(asset.animations.values()))
    for f in np.linspace(0, motion.num_frames - 1, 3).round().astype(int):
        skin = pose_skinning_matrices(m, motion.local_rot[f], motion.root_pos[f],
                                      None if motion.local_pos is None else motion.local_pos[f])
        w = motion.morph_weights[f]
        gpu = renderer.skin_on_gpu(h, skin, morph_weights=w)
        p, _ = morphed_points(m, w)
        ref = skin_points(p, m.joints, m.weights, skin)
        assert np.abs(gpu - ref).max() <= TOL * size, (f, np.abs(gpu - ref).max() / size)
        plain = renderer.skin_on_gpu(h, skin, morph_weights=np.zeros(T))
        assert np.abs(plain - gpu).max() > 300 * TOL * size    # the weights move the drawn vertices


def test_player_frames_carry_the_static_clip_weights(files):
    from tests.render.scenes import frames_from_scene
    from tests.render.scenes import load_scene
    scene = load_scene(str(files[1]))
    c, = scene.characters
    assert c.mesh is not None and c.mesh.morph is not None
    times = np.linspace(0.0, 0.9 * scene.duration, 5)
    got = np.array([f.characters[0].morph_weights for f in frames_from_scene(scene, times)])
    np.testing.assert_allclose(got, c.motion.sample_morph(times), atol=1e-12)
    assert np.abs(got - got[:1]).max() > 0.1
    # the player's single-clip session reports the very weights drawn (one
    # evaluation: core.clip_play.play_character)
    from morphplayer.player.clip_session import ClipSession
    from morphplayer.render.scene import place_characters
    s = ClipSession(scene, place_characters)
    np.testing.assert_array_equal([s.evaluate(t).characters[0].morph_weights for t in times], got)
