"""KHR_draco_mesh_compression: a Draco-compressed copy of a Khronos sample loads
like the original, within the position quantisation we ask the encoder for.

The compressed file is made here: CesiumMan's mesh is encoded with DracoPy's
encoder (14-bit positions; joints, weights, normals and UVs alongside) and
written back as a GLB whose primitive carries the extension, its accessors
keeping only count and type (no bufferView), as Draco exporters write them.
"""
from __future__ import annotations

import numpy as np
import pygltflib as gl
import pytest

from morphplayer.errors import InputError
from morphplayer.io.gltf import read_gltf
from tests.conftest import data_file
from tests.io.test_gltf import raw_accessor

DracoPy = pytest.importorskip("DracoPy", reason="DracoPy (the 'draco' extra) is not installed")

BITS = 14


def _raw(g, blob, i):
    return raw_accessor(g, blob, i, native=True)


def _draco_copy(src, out, required=True):
    """Write ``out``: ``src`` with its one primitive Draco-compressed.
    Returns (positions, quantisation step) of the original."""
    g = gl.GLTF2.load(str(src))
    blob = bytes(g.binary_blob())
    prim = g.meshes[0].primitives[0]
    names = ["POSITION", "NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0"]
    data = {n: _raw(g, blob, getattr(prim.attributes, n)) for n in names}
    faces = _raw(g, blob, prim.indices).reshape(-1, 3).astype(np.uint32)
    pos = data["POSITION"].astype(np.float64)
    enc = DracoPy.encode(pos, faces, quantization_bits=BITS, preserve_order=True,
                         normals=data["NORMAL"].astype(np.float64), tex_coord=data["TEXCOORD_0"].astype(np.float64),
                         generic_attributes={"JOINTS_0": data["JOINTS_0"], "WEIGHTS_0": data["WEIGHTS_0"]})
    # The encoder picks the ids; the extension's map must name them.
    dec = DracoPy.decode(enc)
    by_type = {a["attribute_type"]: a["unique_id"] for a in dec.attributes if a["name"] is None}
    ids = {"POSITION": by_type[0], "NORMAL": by_type[1], "TEXCOORD_0": by_type[3],
           "JOINTS_0": dec.get_attribute_by_name("JOINTS_0")["unique_id"],
           "WEIGHTS_0": dec.get_attribute_by_name("WEIGHTS_0")["unique_id"]}
    new_blob = bytearray(blob)
    while len(new_blob) % 4:
        new_blob.append(0)
    g.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(new_blob), byteLength=len(enc)))
    new_blob += enc
    for n in names + ["indices"]:
        i = prim.indices if n == "indices" else getattr(prim.attributes, n)
        g.accessors[i].bufferView = None
        g.accessors[i].byteOffset = None
    prim.extensions = {"KHR_draco_mesh_compression": {"bufferView": len(g.bufferViews) - 1, "attributes": ids}}
    g.extensionsUsed = list(set((g.extensionsUsed or []) + ["KHR_draco_mesh_compression"]))
    if required:
        g.extensionsRequired = list(set((g.extensionsRequired or []) + ["KHR_draco_mesh_compression"]))
    g.buffers[0].byteLength = len(new_blob)
    g.set_binary_blob(bytes(new_blob))
    g.save_binary(str(out))
    step = float(np.ptp(pos, axis=0).max()) / (2 ** BITS - 1)
    return data, step


def test_draco_cesium_man_matches_uncompressed(tmp_path):
    src = data_file("gltf/CesiumMan.glb")
    out = tmp_path / "cesium_draco.glb"
    raw, step = _draco_copy(src, out)
    a, b = read_gltf(src), read_gltf(out)
    assert b.skeleton.names == a.skeleton.names
    # Bind matrix B is baked in: compare in the loaded (world) space, where
    # B's scale multiplies the quantisation step.
    sB = np.linalg.svd(a.bind_matrix[:3, :3], compute_uv=False).max()
    err = np.abs(b.mesh.positions.astype(np.float64) - a.mesh.positions).max()
    assert 0 < err <= 0.5 * step * sB * (1 + 1e-3) + 1e-6, (err, step * sB)
    np.testing.assert_array_equal(b.mesh.triangles, a.mesh.triangles)
    np.testing.assert_array_equal(b.mesh.joints, a.mesh.joints)
    np.testing.assert_array_equal(b.mesh.weights, a.mesh.weights)     # weights go through losslessly
    np.testing.assert_allclose(b.mesh.uvs, a.mesh.uvs, atol=1e-6)
    np.testing.assert_allclose(b.mesh.inverse_bind, a.mesh.inverse_bind, atol=1e-9)
    for name in a.animations:
        np.testing.assert_array_equal(b.animations[name].local_rot, a.animations[name].local_rot)


def test_draco_required_without_dracopy_says_what_to_install(tmp_path, monkeypatch):
    out = tmp_path / "d.glb"
    src = data_file("gltf/CesiumMan.glb")
    _draco_copy(src, out)
    import builtins
    real_import = builtins.__import__

    def no_draco(name, *args, **kw):
        if name == "DracoPy":
            raise ImportError("no DracoPy")
        return real_import(name, *args, **kw)
    monkeypatch.setattr(builtins, "__import__", no_draco)
    with pytest.raises(InputError) as e:
        read_gltf(out)
    msg = str(e.value)
    assert str(out) in msg and "DracoPy" in msg and "pip install" in msg and "\n" not in msg


def test_corrupt_draco_stream_is_an_input_error(tmp_path):
    out = tmp_path / "bad.glb"
    _draco_copy(data_file("gltf/CesiumMan.glb"), out)
    g = gl.GLTF2.load(str(out))
    blob = bytearray(g.binary_blob())
    bv = g.bufferViews[g.meshes[0].primitives[0].extensions["KHR_draco_mesh_compression"]["bufferView"]]
    blob[bv.byteOffset:bv.byteOffset + bv.byteLength] = b"\x00" * bv.byteLength
    g.set_binary_blob(bytes(blob))
    g.save_binary(str(out))
    with pytest.raises(InputError, match="Draco"):
        read_gltf(out)


def test_real_draco_astronaut_loads():
    a = read_gltf(data_file("corpus/files/quaternius_astronaut.glb"))
    assert a.mesh is not None and a.mesh.num_vertices > 1000
    np.testing.assert_allclose(a.mesh.weights.sum(axis=1), 1.0, atol=1e-5)
    # The mesh stands where the skeleton does (Draco's dequantised positions are in place).
    from morphplayer.core.fk import fk
    wr, wp = fk(a.skeleton, a.skeleton.rest_rot, a.skeleton.offsets[0])
    lo, hi = a.mesh.positions.min(0), a.mesh.positions.max(0)
    inside = np.all((wp >= lo - 0.05 * a.mesh.size()) & (wp <= hi + 0.05 * a.mesh.size()), axis=1)
    assert inside.mean() > 0.8
