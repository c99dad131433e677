"""glTF morph targets and weights channels are read exactly: deltas (dense
and sparse, NORMAL too) baked into the bind space like the vertices, the
mesh's default weights and target names, the weights channel resampled on
the Motion's frames; broken ones are refused in one line."""
from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from morphplayer.core.morph_targets import blend_positions
from morphplayer.errors import InputError
from morphplayer.io.gltf import read_gltf
from tests.conftest import data_file
from tests.io.morph_files import morph_copy


@pytest.mark.parametrize("name", ["RiggedSimple.glb", "CesiumMan.glb"])
def test_deltas_are_baked_like_the_vertices(tmp_path, name):
    src = data_file(f"gltf/{name}")
    p = tmp_path / "m.glb"
    ds = morph_copy(src, p, T=3)
    plain, a = read_gltf(src), read_gltf(p)
    m, B = a.mesh, a.bind_matrix
    assert m.morph.count == 3 and m.morph.names == ("shape0", "shape1", "shape2")
    np.testing.assert_array_equal(m.morph.default, [0.25, 0.0, 0.0])
    np.testing.assert_array_equal(m.positions, plain.mesh.positions)   # the base is untouched
    V = ds[0][0].shape[0]
    for k, (d, dn, rows) in enumerate(ds):
        np.testing.assert_allclose(m.morph.positions[k, :V], d @ B[:3, :3].T, atol=1e-6 * m.size())
        if rows is not None:   # sparse: exactly zero off its rows
            off = np.setdiff1d(np.arange(V), rows)
            assert np.all(m.morph.positions[k, off] == 0.0)
    # A morphed vertex is the baked morphed raw vertex: morph then bind, as glTF does.
    raw = plain.mesh.positions[:V] @ np.linalg.inv(B[:3, :3]).T - np.linalg.inv(B[:3, :3]) @ B[:3, 3]
    w = np.array([0.3, 0.8, -0.2])
    want = (raw + sum(wk * d for wk, (d, _, _) in zip(w, ds))) @ B[:3, :3].T + B[:3, 3]
    got = blend_positions(m.positions, m.morph.positions, w)[:V]
    np.testing.assert_allclose(got, want, atol=1e-5 * m.size())


def test_weights_channel_resampled_on_the_motion_frames(tmp_path):
    p = tmp_path / "m.glb"
    morph_copy(data_file("gltf/CesiumMan.glb"), p, T=2)
    a = read_gltf(p)
    m = next(iter(a.animations.values()))
    js = _json(p)
    ch = js["animations"][0]["channels"][-1]
    assert ch["target"]["path"] == "weights"
    from morphplayer.io.gltf_file import open_gltf
    doc = open_gltf(p)
    smp = js["animations"][0]["samplers"][ch["sampler"]]
    times = doc.accessor(smp["input"], "t")[:, 0]
    vals = doc.accessor(smp["output"], "v")[:, 0].reshape(-1, 2)
    t = np.minimum(np.arange(m.num_frames) / m.fps, times[-1])
    want = np.stack([np.interp(t, times, vals[:, k]) for k in range(2)], 1)
    np.testing.assert_allclose(m.morph_weights, want, atol=1e-9)
    # Carried by the Motion's own edits.
    assert m.slice(3, 9).morph_weights.shape == (6, 2)
    r = m.resampled(60.0)
    np.testing.assert_allclose(r.morph_weights[0], m.morph_weights[0])
    np.testing.assert_allclose(r.morph_weights[-1], m.morph_weights[-1])


def test_file_without_targets_has_none():
    a = read_gltf(data_file("gltf/CesiumMan.glb"))
    assert a.mesh.morph is None
    assert all(m.morph_weights is None for m in a.animations.values())


def _json(p):
    b = p.read_bytes()
    n = struct.unpack("<I", b[12:16])[0]
    return json.loads(b[20:20 + n])


def _rewrite(p, edit):
    b = bytearray(p.read_bytes())
    n = struct.unpack("<I", b[12:16])[0]
    js = json.loads(b[20:20 + n])
    edit(js)
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    rest = b[20 + n:]
    out = b[:12] + struct.pack("<I", len(j)) + b"JSON" + j + rest
    out[8:12] = struct.pack("<I", len(out))
    p.write_bytes(bytes(out))


@pytest.mark.parametrize("edit,msg", [
    (lambda js: js["meshes"][0]["primitives"][0]["targets"][0].update(POSITION=6), "elements for"),
    (lambda js: js["animations"][0]["samplers"][-1].update(output=js["animations"][0]["samplers"][-1]["input"]),
     "weights for"),
    (lambda js: js["meshes"][0].update(weights=[0.5]), "expected 2 numbers"),
    (lambda js: js["meshes"][0]["primitives"][0].update(targets="x"), "targets is not an array"),
])
def test_broken_morph_data_is_refused_in_one_line(tmp_path, edit, msg):
    p = tmp_path / "m.glb"
    morph_copy(data_file("gltf/RiggedSimple.glb"), p, T=2)
    _rewrite(p, edit)
    with pytest.raises(InputError) as e:
        read_gltf(p)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_unit_and_up_conversion_moves_the_deltas_with_the_vertices(tmp_path):
    """``transform_mesh`` (``--units``/``--up``): a morphed vertex converted =
    the converted vertex morphed."""
    from morphplayer.core.units import Placement, transform_mesh
    p = tmp_path / "m.glb"
    morph_copy(data_file("gltf/RiggedSimple.glb"), p, T=2)
    m = read_gltf(p).mesh
    pl = Placement(scale=0.01, unit="cm", up="Z")
    c = transform_mesh(m, pl)
    T = pl.matrix()
    w = np.array([0.7, -0.4])
    want = blend_positions(m.positions, m.morph.positions, w) @ T[:3, :3].T
    got = blend_positions(c.positions, c.morph.positions, w)
    np.testing.assert_allclose(got, want, atol=1e-6 * float(np.abs(want).max()))
    assert c.morph.normals is not None and c.morph.names == m.morph.names


def test_weights_past_the_sample_cap_are_refused_before_sampling(tmp_path, monkeypatch):
    from morphplayer.io import gltf_anim
    p = tmp_path / "m.glb"
    J = read_gltf(data_file("gltf/RiggedSimple.glb")).skeleton.num_joints
    morph_copy(data_file("gltf/RiggedSimple.glb"), p, T=J + 3)
    F = next(iter(read_gltf(p).animations.values())).num_frames
    monkeypatch.setattr(gltf_anim, "MAX_SAMPLES", F * J)   # the joints fit, the weights do not
    with pytest.raises(InputError, match="morph weights"):
        read_gltf(p)
