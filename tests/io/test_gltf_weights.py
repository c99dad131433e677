"""Broken skin weights (NaN, inf, negative, all zero) are repaired, not refused.

A copy of Khronos' RiggedSimple is edited with pygltflib: six vertices get
weights of each broken kind, and the loaded weights are checked exactly
against the repair rule (zero the non-finite and negative ones, renormalise;
a vertex with nothing left goes wholly to its strongest influence, or to the
skin's root joint).
"""
from __future__ import annotations

import warnings

import numpy as np
import pygltflib as gl
import pytest

from morphplayer.io.gltf import GltfWarning, read_gltf
from morphplayer.io.gltf_mesh import repair_weights
from tests.conftest import data_file

NAN, INF = np.nan, np.inf
# (weights written to the file, weights expected after the repair)
CASES = [
    ([NAN, 0.25, 0.25, 0.0], [0.0, 0.5, 0.5, 0.0]),     # one NaN: dropped, the rest renormalised
    ([NAN, NAN, NAN, NAN], "root"),                     # nothing left: the skin's root joint
    ([INF, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]),       # +inf: that joint, wholly
    ([-0.2, 0.6, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]),      # negative clipped
    ([-0.1, -0.7, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]),     # only negatives: the strongest |w|
    ([0.2, 0.2, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0]),       # sum far from 1: renormalised, not "broken"
]


def _broken_copy(tmp_path, suffix=".glb"):
    src = data_file("gltf/RiggedSimple.glb")
    g = gl.GLTF2.load(str(src))
    blob = bytearray(g.binary_blob())
    prim = g.meshes[0].primitives[0]
    wa, ja = g.accessors[prim.attributes.WEIGHTS_0], g.accessors[prim.attributes.JOINTS_0]
    assert wa.componentType == gl.FLOAT and ja.componentType == gl.UNSIGNED_SHORT
    wv, jv = g.bufferViews[wa.bufferView], g.bufferViews[ja.bufferView]
    w_off = (wv.byteOffset or 0) + (wa.byteOffset or 0)
    j_off = (jv.byteOffset or 0) + (ja.byteOffset or 0)
    w_stride, j_stride = wv.byteStride or 16, jv.byteStride or 8
    verts = [10, 40, 70, 100, 130, 150]
    for v, (w, _) in zip(verts, CASES):
        blob[w_off + v * w_stride:w_off + v * w_stride + 16] = np.asarray(w, np.float32).tobytes()
        # Slot k names skin joint k % 2, so every influence is a real joint.
        blob[j_off + v * j_stride:j_off + v * j_stride + 8] = np.array([0, 1, 0, 1], np.uint16).tobytes()
    g.set_binary_blob(bytes(blob))
    out = tmp_path / f"broken{suffix}"
    g.save_binary(str(out))
    return out, g, verts


def test_broken_weights_are_repaired_with_one_warning(tmp_path):
    path, g, verts = _broken_copy(tmp_path)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        a = read_gltf(path)
    msgs = [str(w.message) for w in rec if issubclass(w.category, GltfWarning)]
    repair = [m for m in msgs if "skin weights" in m]
    assert len(repair) == 1, msgs
    assert str(path) in repair[0] and "of 5 vertices repaired" in repair[0] and "3 with no weight" in repair[0]

    skin = g.skins[0]
    names = {n: (g.nodes[n].name) for n in skin.joints}
    sk_index = [a.skeleton.names.index(names[n]) for n in skin.joints]   # slot -> skeleton joint
    root = a.skeleton.names.index(names[skin.skeleton])
    for v, (_, want) in zip(verts, CASES):
        w, j = a.mesh.weights[v], a.mesh.joints[v]
        if want == "root":
            dense = np.zeros(a.skeleton.num_joints)
            np.add.at(dense, j, w)
            assert dense[root] == 1.0 and dense.sum() == 1.0
            continue
        want = np.asarray(want)
        np.testing.assert_array_equal(w, want.astype(np.float32))
        for k in np.nonzero(want)[0]:
            assert j[k] == sk_index[k % 2]
    # Every row of the whole mesh sums to 1 and names a skeleton joint.
    np.testing.assert_allclose(a.mesh.weights.sum(axis=1), 1.0, atol=1e-6)
    assert a.mesh.joints.min() >= 0 and a.mesh.joints.max() < a.skeleton.num_joints


def test_real_wasp_with_nan_weights_loads():
    """Quaternius' wasp has NaN skin weights (the corpus file that was refused whole)."""
    p = data_file("corpus/files/quaternius_wasp.glb")
    with pytest.warns(GltfWarning, match=r"skin weights of \d+ vertices repaired"):
        a = read_gltf(p)
    assert np.all(np.isfinite(a.mesh.weights))
    np.testing.assert_allclose(a.mesh.weights.sum(axis=1), 1.0, atol=1e-6)


def test_repair_weights_rule_and_junk_slots():
    jt = np.array([[5, 1, 9, 9], [2, 3, 9, 9], [9, 9, 9, 9]])   # 9: junk on unweighted slots
    wt = np.array([[0.3, 0.3, 0.0, 0.0], [0.0, NAN, -INF, 0.0], [0.0, 0.0, 0.0, 0.0]])
    j, w, fixed, bound = repair_weights(np.where(wt != 0, jt, 0), wt, root_slot=4)
    assert (fixed, bound) == (2, 2)
    np.testing.assert_array_equal(w, [[0.5, 0.5, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]])
    # -inf is finite nowhere and negative: its |w| is not finite, so the row goes to the root.
    assert j[1, 0] == 4 and j[2, 0] == 4
    assert j[0, 0] == 5 and j[0, 1] == 1
    # A negative weight on a junk slot is dropped, never chosen (nj = 6 joints).
    j, w, fixed, bound = repair_weights(np.array([[9, 2, 0, 0]]), np.array([[-0.9, -0.1, 0, 0]]), 4, nj=6)
    assert (fixed, bound) == (1, 1) and j[0, 1] == 2 and w[0, 1] == 1.0


def test_clean_files_do_not_warn():
    p = data_file("gltf/CesiumMan.glb")   # sums down to 0.18: renormalised quietly
    with warnings.catch_warnings():
        warnings.simplefilter("error", GltfWarning)
        read_gltf(p)
