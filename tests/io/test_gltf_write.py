"""GLB writer: structural validity per glTF 2.0 and exact round trips.

The file is read back twice: with pygltflib and a small accessor decoder
here (independent of our reader), and with ``morphplayer.io.gltf.read_gltf``.
``check_glb`` is also used by tests/assetgen/test_assets.py on the built-in assets.
"""
from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from morphplayer.core.fk import fk, world_matrices
from morphplayer.core.motion import Motion
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.skinning import SkinnedMesh
from morphplayer.core.quat import qmul, qnormalize
from morphplayer.io.gltf_write import glb_bytes, write_glb

pygltflib = pytest.importorskip("pygltflib")

_NP = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_NC = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def load_glb(path):
    """``(gltf, blob, acc)`` where ``acc(i)`` decodes accessor ``i`` to ``(count, ncomp)``."""
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()

    def acc(i):
        a = g.accessors[i]
        bv = g.bufferViews[a.bufferView]
        dt = np.dtype(_NP[a.componentType])
        n = _NC[a.type]
        start = (bv.byteOffset or 0) + (a.byteOffset or 0)
        stride = bv.byteStride or dt.itemsize * n
        assert stride == dt.itemsize * n, "writer uses tightly packed views"
        return np.frombuffer(blob, dt, a.count * n, start).reshape(a.count, n)
    return g, blob, acc


def qdiff(a, b):
    """Distance between quaternion arrays up to sign (well conditioned, unlike an arccos)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def _rw(arr):
    return [float(x) for x in arr]


def check_glb(path):
    """Assert the structural rules of glTF 2.0 that a validator checks; returns ``(g, acc)``."""
    raw = open(path, "rb").read()
    magic, version, length = struct.unpack("<4sII", raw[:12])
    assert magic == b"glTF" and version == 2 and length == len(raw)
    jlen, jtype = struct.unpack("<I4s", raw[12:20])
    assert jtype == b"JSON" and jlen % 4 == 0
    blen, btype = struct.unpack("<I4s", raw[20 + jlen:28 + jlen])
    assert btype == b"BIN\0" and blen % 4 == 0 and 28 + jlen + blen == len(raw)
    doc = json.loads(raw[20:20 + jlen])
    assert doc["asset"]["version"] == "2.0"
    g, blob, acc = load_glb(path)
    assert len(g.buffers) == 1 and g.buffers[0].byteLength <= blen
    for bv in g.bufferViews:
        assert bv.byteOffset % 4 == 0
        assert bv.byteOffset + bv.byteLength <= g.buffers[0].byteLength
    for i, a in enumerate(g.accessors):
        bv = g.bufferViews[a.bufferView]
        size = np.dtype(_NP[a.componentType]).itemsize * _NC[a.type]
        assert (a.byteOffset or 0) % np.dtype(_NP[a.componentType]).itemsize == 0
        assert (a.byteOffset or 0) + a.count * size <= bv.byteLength, f"accessor {i} overruns its view"
        data = acc(i)
        assert np.all(np.isfinite(data)) if data.dtype.kind == "f" else True
        if a.min:                   # when present, min/max must be the exact bounds
            assert _rw(data.min(0)) == a.min and _rw(data.max(0)) == a.max, f"accessor {i} min/max"
    for node in g.nodes:
        if node.rotation is not None:
            assert abs(np.linalg.norm(node.rotation) - 1.0) < 1e-6
    for skin in g.skins:
        ib = acc(skin.inverseBindMatrices)
        assert ib.shape == (len(skin.joints), 16)
        assert np.allclose(ib.reshape(-1, 4, 4)[:, :3, 3], 0.0), "column-major: bottom row is 0 0 0 1"
        assert np.allclose(ib.reshape(-1, 4, 4)[:, 3, 3], 1.0)
    for mesh in g.meshes:
        for prim in mesh.primitives:
            at = prim.attributes
            pa = g.accessors[at.POSITION]
            assert pa.min and pa.max, "POSITION needs min/max"
            V = pa.count
            if at.NORMAL is not None:
                assert np.allclose(np.linalg.norm(acc(at.NORMAL), axis=1), 1.0, atol=1e-5)
            if at.JOINTS_0 is not None:
                j, w = acc(at.JOINTS_0), acc(at.WEIGHTS_0)
                assert j.shape == (V, 4) and w.shape == (V, 4)
                assert g.bufferViews[g.accessors[at.JOINTS_0].bufferView].target == 34962
                assert j.max() < len(g.skins[0].joints)
                assert np.all(w >= 0.0) and np.allclose(w.sum(1), 1.0, atol=1e-6)
            idx = acc(prim.indices).ravel()
            assert idx.max() < V and len(idx) % 3 == 0
            assert g.bufferViews[g.accessors[prim.indices].bufferView].target == 34963
    for an in g.animations:
        for s in an.samplers:
            ia = g.accessors[s.input]
            assert ia.min and ia.max, "animation input needs min/max"
            t = acc(s.input).ravel()
            assert np.all(np.diff(t) > 0.0), "key times strictly increasing"
            assert s.interpolation == "LINEAR"
        for ch in an.channels:
            out = acc(an.samplers[ch.sampler].output)
            assert out.shape[0] == g.accessors[an.samplers[ch.sampler].input].count
            if ch.target.path == "rotation":
                assert out.shape[1] == 4
                assert np.allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-6), "unit quaternions"
    return g, acc


# ------------------------------------------------------------------ fixtures
def _axis_q(axis, deg):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    h = np.radians(np.asarray(deg, float)) / 2
    return np.concatenate([np.cos(h)[..., None], np.sin(h)[..., None] * axis], -1)


def small_rig():
    """4 joints with non-identity rest rotations; a motion animating joint 2's translation."""
    rest = np.stack([_axis_q([0, 1, 0], 30), _axis_q([1, 0, 0], -20), _axis_q([0, 0, 1], 45),
                     _axis_q([1, 1, 0], 10)])
    sk = Skeleton(("root", "a", "b", "c"), [-1, 0, 1, 1],
                  [[0.1, 1.0, -0.2], [0.0, 0.5, 0.0], [0.0, 0.4, 0.1], [0.2, 0.3, 0.0]], rest)
    F = 7
    t = np.arange(F)[:, None]
    lr = qmul(_axis_q([0.3, 1, 0.2], 9.0 * t), rest[None])
    lr[3] *= -1.0                          # same rotation, opposite sign: the writer must fix it
    rp = np.array([0.1, 1.0, -0.2]) + 0.05 * t * np.array([0, 0.2, 1.0])
    lp = np.broadcast_to(sk.offsets, (F, 4, 3)).copy()
    lp[:, 2, 1] += 0.01 * np.arange(F)     # joint b's bone grows
    return sk, Motion(sk, 24.0, lr, rp, lp, name="Grow")


def small_mesh(sk):
    wr, wp = sk.rest_world()
    pos = np.concatenate([wp + [0.05, 0, 0], wp - [0.05, 0, 0]])
    tri = np.array([[0, 1, 4], [1, 5, 4], [1, 2, 5], [2, 6, 5], [1, 3, 7], [1, 7, 5]], np.int32)
    V = len(pos)
    joints = np.zeros((V, 4), np.uint16)
    joints[:, 0] = np.arange(V) % 4
    joints[:, 1] = (np.arange(V) + 1) % 4
    w = np.zeros((V, 4), np.float32)
    w[:, 0], w[:, 1] = 0.75, 0.25
    n = np.tile([[0.0, 0.0, 1.0]], (V, 1))
    ib = np.linalg.inv(world_matrices(wr, wp))
    return SkinnedMesh(sk, pos.astype(np.float32), tri, joints, w, ib, n.astype(np.float32),
                       base_color=np.array([0.2, 0.4, 0.6, 1.0]), name="Blob")


@pytest.fixture
def written(tmp_path):
    sk, mo = small_rig()
    mesh = small_mesh(sk)
    p = tmp_path / "rig.glb"
    write_glb(p, sk, {"Grow": mo, "Still": Motion(sk, 24.0, mo.local_rot[:1].repeat(2, 0),
                                                        mo.root_pos[:1].repeat(2, 0))}, mesh)
    return p, sk, mo, mesh


# --------------------------------------------------------------------- tests
def test_structure_is_valid(written):
    p, sk, mo, mesh = written
    g, acc = check_glb(p)
    assert [n.name for n in g.nodes[:4]] == list(sk.names)
    assert g.scenes[g.scene].nodes == [0, 4] and g.nodes[4].mesh == 0 and g.nodes[4].skin == 0
    assert g.skins[0].joints == [0, 1, 2, 3] and g.skins[0].skeleton == 0
    assert g.nodes[0].children == [1] and g.nodes[1].children == [2, 3]
    assert g.materials[0].pbrMetallicRoughness.baseColorFactor == [0.2, 0.4, 0.6, 1.0]
    assert [a.name for a in g.animations] == ["Grow", "Still"]


def test_round_trip_with_pygltflib(written):
    p, sk, mo, mesh = written
    g, acc = check_glb(p)
    # Rest pose: node TRS, quaternions xyzw.
    for j in range(4):
        assert np.allclose(g.nodes[j].translation, sk.offsets[j], atol=1e-7)
        assert np.allclose(np.array(g.nodes[j].rotation)[[3, 0, 1, 2]], sk.rest_rot[j], atol=1e-6)
    # Inverse bind matrices are stored column-major.
    ib = acc(g.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    assert np.allclose(ib, mesh.inverse_bind, atol=1e-6)
    # World matrices from the written TRS times the IBMs are the identity at rest.
    wr, wp = fk(sk, np.array([np.array(n.rotation)[[3, 0, 1, 2]] for n in g.nodes[:4]]),
                np.array(g.nodes[0].translation))
    assert np.allclose(world_matrices(wr, wp) @ ib, np.eye(4), atol=1e-5)
    at = g.meshes[0].primitives[0].attributes
    assert np.array_equal(acc(at.POSITION), mesh.positions)
    assert np.array_equal(acc(at.JOINTS_0), mesh.joints)
    assert np.array_equal(acc(at.WEIGHTS_0), mesh.weights)
    assert np.array_equal(acc(g.meshes[0].primitives[0].indices).reshape(-1, 3), mesh.triangles)
    # Animation: translation only for the root and the joint whose offset moves.
    an = g.animations[0]
    chans = {(c.target.node, c.target.path): acc(an.samplers[c.sampler].output) for c in an.channels}
    assert set(k for k in chans if k[1] == "translation") == {(0, "translation"), (2, "translation")}
    assert all((j, "rotation") in chans for j in range(4))
    t = acc(an.samplers[0].input).ravel()
    assert np.allclose(t, np.arange(mo.num_frames) / 24.0, atol=1e-7)
    assert np.allclose(chans[(0, "translation")], mo.root_pos, atol=1e-6)
    assert np.allclose(chans[(2, "translation")], mo.local_pos[:, 2], atol=1e-6)
    for j in range(4):
        q = chans[(j, "rotation")][:, [3, 0, 1, 2]].astype(np.float64)
        assert np.all(qdiff(q, mo.local_rot[:, j]) < 1e-6)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0.0), "sign-continuous track"


def test_round_trip_with_read_gltf(written):
    gltf = pytest.importorskip("morphplayer.io.gltf")
    p, sk, mo, mesh = written
    a = gltf.read_gltf(p, fps=24.0)
    assert a.skeleton.names == sk.names
    assert np.array_equal(a.skeleton.parents, sk.parents)
    assert np.allclose(a.skeleton.offsets, sk.offsets, atol=1e-6)
    assert np.all(qdiff(a.skeleton.rest_rot, sk.rest_rot) < 1e-6)
    m = a.animations["Grow"]
    assert m.num_frames == mo.num_frames
    assert np.all(qdiff(m.local_rot, mo.local_rot) < 1e-5)
    assert np.allclose(m.root_pos, mo.root_pos, atol=1e-5)
    assert np.allclose(m.translations(), mo.translations(), atol=1e-5)
    assert np.allclose(a.mesh.inverse_bind, mesh.inverse_bind, atol=1e-5)
    assert np.allclose(a.mesh.positions, mesh.positions, atol=1e-6)
    assert np.allclose(np.asarray(a.mesh.base_color)[:4], [0.2, 0.4, 0.6, 1.0])
    assert list(a.animations) == ["Grow", "Still"]


def test_motions_as_list_single_and_none(tmp_path):
    sk, mo = small_rig()
    p = tmp_path / "l.glb"
    write_glb(p, sk, [mo, mo])
    g, _ = check_glb(p)
    assert [a.name for a in g.animations] == ["Grow", "Grow_"]
    assert not g.meshes and len(g.skins) == 1      # skeleton still findable without a mesh
    write_glb(p, sk, mo)
    assert [a.name for a in check_glb(p)[0].animations] == ["Grow"]
    write_glb(p, sk, None)
    g, acc = check_glb(p)
    assert not g.animations
    ib = acc(g.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    assert np.allclose(world_matrices(*sk.rest_world()) @ ib, np.eye(4), atol=1e-6)


def test_deterministic_bytes():
    sk, mo = small_rig()
    mesh = small_mesh(sk)
    assert glb_bytes(sk, {"Grow": mo}, mesh) == glb_bytes(sk, {"Grow": mo}, mesh)


def test_refuses_motion_of_another_skeleton_without_touching_the_file(tmp_path):
    sk, mo = small_rig()
    other = Skeleton(("x", "y"), [-1, 0], [[0, 0, 0], [0, 1, 0]])
    p = tmp_path / "keep.glb"
    p.write_bytes(b"old")
    with pytest.raises(ValueError, match="another skeleton"):
        write_glb(p, sk, {"bad": Motion(other, 30.0, qnormalize(np.ones((2, 2, 4))), np.zeros((2, 3)))})
    assert p.read_bytes() == b"old"
    assert [q.name for q in tmp_path.iterdir()] == ["keep.glb"]   # no temp file left behind


def test_more_than_four_influences_use_a_second_set(tmp_path):
    sk, mo = small_rig()
    mesh = small_mesh(sk)
    V = mesh.num_vertices
    mesh.joints = np.tile(np.array([0, 1, 2, 3, 1], np.uint16), (V, 1))
    mesh.weights = np.tile(np.array([0.4, 0.2, 0.2, 0.1, 0.1], np.float32), (V, 1))
    p = tmp_path / "k5.glb"
    write_glb(p, sk, None, mesh)
    g, _, acc = load_glb(p)
    at = g.meshes[0].primitives[0].attributes
    w = np.concatenate([acc(at.WEIGHTS_0), acc(at.WEIGHTS_1)], 1)
    j = np.concatenate([acc(at.JOINTS_0), acc(at.JOINTS_1)], 1)
    assert np.allclose(w.sum(1), 1.0) and np.all(w[:, 5:] == 0) and np.all(j[:, 5:] == 0)
    assert np.array_equal(j[:, :5], mesh.joints)
