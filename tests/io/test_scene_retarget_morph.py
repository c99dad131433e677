"""A scene's ``retarget`` key carries the clip's morph-target weights onto the
target character's mesh, through the ``retarget`` command's own code
(issue 15): the frames the player draws hold the source clip's weights.

On copies of CesiumMan given morph targets (:mod:`tests.io.morph_files`);
the identity map binds the two copies' joints."""
from __future__ import annotations

import json

import numpy as np
import pytest

from morphplayer.io.gltf import read_gltf
from tests.render.scenes import frames_from_scene
from tests.render.scenes import load_scene

from tests.conftest import data_file
from tests.io.morph_files import morph_copy


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene_retarget_weights")
    man = data_file("gltf/CesiumMan.glb")
    morph_copy(man, d / "src.glb", T=3, prefix="shape")
    # the target: same names, no weights animation of its own (so any weights
    # it plays came from the source clip)
    morph_copy(man, d / "tgt.glb", T=3, prefix="shape", animate=False)
    morph_copy(man, d / "other.glb", T=2, prefix="face", animate=False)
    names = read_gltf(d / "tgt.glb").skeleton.names
    (d / "id.map.json").write_text(json.dumps({"pairs": [[n, n] for n in names]}))
    return d


def _scene(folder, target, name):
    doc = {"version": 1, "name": name,
           "a": {"motion": "src.glb"},
           "b": {"motion": target, "retarget": {"from": "src.glb", "map": "id.map.json"}}}
    p = folder / f"{name}.scene.json"
    p.write_text(json.dumps(doc))
    return p


def test_the_retargeted_character_plays_the_source_weights(folder):
    scene = load_scene(_scene(folder, "tgt.glb", "same"))
    a, b = scene.characters
    assert b.mesh.morph is not None and b.mesh.morph.names == ("shape0", "shape1", "shape2")
    src = next(iter(read_gltf(folder / "src.glb").animations.values()))
    assert read_gltf(folder / "tgt.glb").animations and all(
        m.morph_weights is None for m in read_gltf(folder / "tgt.glb").animations.values())
    assert b.motion.morph_weights is not None
    np.testing.assert_allclose(b.motion.morph_weights, src.morph_weights, atol=1e-12)  # frame for frame
    times = np.linspace(0.0, 0.9 * scene.duration, 7)
    frames = frames_from_scene(scene, times)
    got = np.array([{d.handle: d for d in f.characters}["b"].morph_weights for f in frames])
    np.testing.assert_allclose(got, src.sample_morph(times), atol=1e-9)
    # the weights the player draws are animated (the check can fail) and are A's
    assert np.abs(got - got[:1]).max() > 0.1
    ga = np.array([{d.handle: d for d in f.characters}["a"].morph_weights for f in frames])
    np.testing.assert_allclose(got, ga, atol=1e-9)


def test_a_mismatched_target_warns_once_and_plays_its_defaults(folder):
    with pytest.warns(UserWarning) as rec:
        scene = load_scene(_scene(folder, "other.glb", "other"))
    msgs = [str(r.message) for r in rec if "morph target" in str(r.message)]
    assert len(msgs) == 1 and "\n" not in msgs[0] and "has 2" in msgs[0]  # it saw the mesh
    b = scene.characters[1]
    assert b.motion.morph_weights is None
    f, = frames_from_scene(scene, [0.3])
    assert {d.handle: d for d in f.characters}["b"].morph_weights is None  # the mesh's defaults show
