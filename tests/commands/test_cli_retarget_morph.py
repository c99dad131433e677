"""``retarget`` carries a source clip's morph-target weights (issue 15).

On copies of Khronos samples given targets (:mod:`tests.io.morph_files`):
matching names carry each target's weights frame for frame (read back from
OUT.glb to float32, the weights channel on the target's mesh node; the
Khronos validator adds no issue); the same count under other names carries
them by index with a warning; a count mismatch, or a target without
targets, warns once on one line and writes the clip without weights (exit
0); partial name matches keep the target's defaults for the others.  And the
player plays the carried weights: a session on OUT.glb's clip draws them."""
from __future__ import annotations

import json

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.io.gltf import read_gltf

from tests.conftest import data_file
from tests.io.morph_files import morph_copy
from tests.interop.test_validator import validate  # noqa: F401 - the validator fixture

NAME = "carried"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("retarget_morph")
    man = data_file("gltf/CesiumMan.glb")
    out = {}
    for key, T, prefix in (("src3", 3, "shape"), ("tgt3", 3, "shape"), ("other3", 3, "face"),
                           ("src2", 2, "shape")):
        p = d / f"{key}.glb"
        morph_copy(man, p, T=T, prefix=prefix)
        out[key] = p
    names = read_gltf(out["tgt3"]).skeleton.names
    mp = d / "id.json"
    mp.write_text(json.dumps({"pairs": [[n, n] for n in names]}))
    out["map"] = mp
    out["plain"] = man
    return out


def _run(capsys, files, src, tgt, out):
    rc = main(["retarget", str(files[src]), "--onto", str(files[tgt]), "--map", str(files["map"]),
               "-o", str(out), "--name", NAME, "--no-contacts"])
    err = capsys.readouterr().err
    return rc, [ln for ln in err.splitlines() if "warning:" in ln]


def _weights_out(path):
    a = read_gltf(path)
    return a.animations[NAME].morph_weights, a


def _src_weights(path):
    a = read_gltf(path)
    return next(iter(a.animations.values())).morph_weights


def test_matching_names_carry_every_weight_and_validate(tmp_path, capsys, files, validate):
    out = tmp_path / "out.glb"
    rc, warns = _run(capsys, files, "src3", "tgt3", out)
    assert rc == 0 and warns == []
    got, asset = _weights_out(out)
    src = _src_weights(files["src3"])
    assert got is not None and got.shape == src.shape
    assert np.abs(got - src).max() <= 1e-6          # float32 keys
    assert np.abs(src - src[:1]).max() > 0.1        # animated: the check can fail
    # one weights channel, on the mesh node, F x T values
    import pygltflib as gl
    g = gl.GLTF2.load(str(out))
    an = next(a for a in g.animations if a.name == NAME)
    ch = [c for c in an.channels if c.target.path == "weights"]
    node, = asset.mesh.morph.slots
    assert [c.target.node for c in ch] == [node]
    assert g.accessors[an.samplers[ch[0].sampler].output].count == src.size
    assert validate(out) <= validate(files["tgt3"])  # no new validator issue


def test_same_count_other_names_by_index_with_a_warning(tmp_path, capsys, files):
    out = tmp_path / "out.glb"
    rc, warns = _run(capsys, files, "src3", "other3", out)
    assert rc == 0 and len(warns) == 1 and "by index" in warns[0]
    got, _ = _weights_out(out)
    assert np.abs(got - _src_weights(files["src3"])).max() <= 1e-6


@pytest.mark.parametrize("src,tgt", [("src3", "plain"), ("src3", "tgt2")])
def test_mismatch_warns_on_one_line_and_writes_no_weights(tmp_path, capsys, files, src, tgt):
    if tgt == "tgt2":   # 3 source targets named shape*, 2 target targets named face*
        files = dict(files, tgt2=tmp_path / "tgt2.glb")
        morph_copy(data_file("gltf/CesiumMan.glb"), files["tgt2"], T=2, prefix="face")
    out = tmp_path / "out.glb"
    rc, warns = _run(capsys, files, src, tgt, out)
    assert rc == 0 and len(warns) == 1 and "not carried" in warns[0]
    got, _ = _weights_out(out)
    if tgt == "plain":
        assert got is None
    else:   # the file's own weights channel is another clip's: the new clip has none (the defaults)
        import pygltflib as gl
        an = next(a for a in gl.GLTF2.load(str(out)).animations if a.name == NAME)
        assert not [c for c in an.channels if c.target.path == "weights"]


def test_partial_names_keep_the_targets_defaults(tmp_path, capsys, files):
    out = tmp_path / "out.glb"
    rc, warns = _run(capsys, files, "src2", "tgt3", out)
    assert rc == 0 and len(warns) == 1 and "'shape2'" in warns[0]
    got, asset = _weights_out(out)
    src = _src_weights(files["src2"])
    assert np.abs(got[:, :2] - src).max() <= 1e-6
    np.testing.assert_allclose(got[:, 2], asset.mesh.morph.default[2], atol=1e-7)


def test_player_plays_the_carried_weights(tmp_path, capsys, files):
    from tests.render.scenes import frames_from_scene
    from tests.render.scenes import load_scene
    out = tmp_path / "out.glb"
    assert _run(capsys, files, "src3", "tgt3", out)[0] == 0
    scene = load_scene(f"{out}#{NAME}")
    c, = scene.characters
    times = np.linspace(0.0, 0.9 * c.motion.duration, 4)
    frames = frames_from_scene(scene, times)
    src = read_gltf(files["src3"])
    want = next(iter(src.animations.values())).sample_morph(times)
    got = np.stack([f.characters[0].morph_weights for f in frames])
    assert np.abs(got - want).max() <= 1e-5
