"""Several materials on one skinned mesh (glTF primitives of one skin, a body
and its eyes): each run of triangles keeps its own colour, texture and
culling, in the loader and on screen."""
from __future__ import annotations

import json
import struct

import numpy as np

from morphplayer.io.gltf import read_gltf
from tests.conftest import data_file

BLUE = [0.05, 0.1, 0.9, 1.0]


def _glb_parts(path):
    b = path.read_bytes()
    n = struct.unpack("<I", b[12:16])[0]
    return b, json.loads(b[20:20 + n]), b[20 + n:]


def _write_glb(dst, b, js, rest):
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    body = struct.pack("<I", len(j)) + b"JSON" + j + rest
    dst.write_bytes(b[:8] + struct.pack("<I", 12 + len(body)) + body)


def split_cesium_man(dst, cuts=(0.5,), materials=("own", "blue")):
    """CesiumMan with its one primitive cut into runs of triangles at the
    fractions ``cuts``; run k gets ``materials[k]``: "own" (its textured
    material) or "blue" (an untextured, double-sided blue one)."""
    b, js, rest = _glb_parts(data_file("gltf/CesiumMan.glb"))
    prim = js["meshes"][0]["primitives"][0]
    acc = js["accessors"][prim["indices"]]
    assert acc["componentType"] == 5123  # unsigned short: 2 bytes an index
    tris = acc["count"] // 3
    edges = [0] + [int(round(c * tris)) for c in cuts] + [tris]
    js["materials"].append({"name": "blue", "pbrMetallicRoughness": {"baseColorFactor": BLUE},
                            "doubleSided": True})
    blue = len(js["materials"]) - 1
    prims = []
    for k, (t0, t1) in enumerate(zip(edges[:-1], edges[1:])):
        a = dict(acc, count=3 * (t1 - t0), byteOffset=acc.get("byteOffset", 0) + 6 * t0)
        a.pop("min", None), a.pop("max", None)
        js["accessors"].append(a)
        p = dict(prim, indices=len(js["accessors"]) - 1)
        p["material"] = prim["material"] if materials[k] == "own" else blue
        prims.append(p)
    js["meshes"][0]["primitives"] = prims
    _write_glb(dst, b, js, rest)
    return edges


def test_two_materials_become_two_parts(tmp_path):
    orig = read_gltf(data_file("gltf/CesiumMan.glb")).mesh
    assert orig.parts == ()                       # one material: no parts, the mesh's own fields
    out = tmp_path / "two.glb"
    edges = split_cesium_man(out)
    m = read_gltf(out).mesh
    # Each primitive brings its own vertices (here both read the same accessor):
    # the second run's triangles index the second copy.
    V, k = orig.num_vertices, edges[1]
    assert m.num_vertices == 2 * V
    np.testing.assert_array_equal(m.triangles[:k], orig.triangles[:k])
    np.testing.assert_array_equal(m.triangles[k:], orig.triangles[k:] + V)
    assert [(p.first, p.count) for p in m.parts] == [(edges[0], edges[1]), (edges[1], edges[2] - edges[1])]
    own, blue = m.parts
    np.testing.assert_allclose(own.base_color, orig.base_color)
    assert own.texture is orig.texture or np.array_equal(own.texture, orig.texture)
    assert own.double_sided is False
    np.testing.assert_allclose(blue.base_color, BLUE)
    assert blue.texture is None and blue.double_sided is True
    # The mesh-level fields still describe the first material (older callers).
    assert m.texture is own.texture and np.allclose(m.base_color, own.base_color)


def test_equal_neighbours_merge_and_a_material_can_return(tmp_path):
    out = tmp_path / "three.glb"
    edges = split_cesium_man(out, cuts=(0.3, 0.6, 0.8), materials=("own", "own", "blue", "own"))
    m = read_gltf(out).mesh
    assert [(p.first, p.count) for p in m.parts] == [
        (0, edges[2]), (edges[2], edges[3] - edges[2]), (edges[3], edges[4] - edges[3])]
    assert m.parts[0].texture is m.parts[2].texture  # one image, read once
