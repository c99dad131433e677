"""One character, several skins (VRM avatars: one per body part over shared
bones): every skin sharing a joint with the loaded one joins the mesh.

Built from RiggedSimple: a second mesh node draws the same cylinder through a
second skin that lists the two bones the other way round, its vertices in
another mesh space (moved and turned by ``C``, its inverse bind matrices
``IBM @ inv(C)`` to match).  Skinned, the copy must land exactly on the
original at every frame.
"""
from __future__ import annotations

import warnings

import numpy as np
import pygltflib as gl
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core.skinning import pose_skinning_matrices, skin_vertices
from morphplayer.io.gltf import GltfWarning, read_gltf
from tests.conftest import data_file


def _add(g, blob, arr, typ, ctype=gl.FLOAT):
    arr = np.ascontiguousarray(arr, {gl.FLOAT: "<f4", gl.UNSIGNED_SHORT: "<u2"}[ctype])
    while len(blob) % 4:
        blob.append(0)
    g.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(blob), byteLength=arr.nbytes))
    blob += arr.tobytes()
    n = {gl.VEC3: 3, gl.VEC4: 4, gl.MAT4: 16}[typ]
    kw = dict(min=arr.reshape(-1, n).min(0).tolist(), max=arr.reshape(-1, n).max(0).tolist()) if typ == gl.VEC3 else {}
    g.accessors.append(gl.Accessor(bufferView=len(g.bufferViews) - 1, componentType=ctype,
                                   count=arr.size // n, type=typ, **kw))
    return len(g.accessors) - 1


def _two_skin_file(tmp_path, bad_pose=False, joints2=(4, 3)):
    g = gl.GLTF2.load(str(data_file("gltf/RiggedSimple.glb")))
    blob = bytearray(g.binary_blob())
    prim = g.meshes[0].primitives[0]

    def raw(i, dt, n):
        a = g.accessors[i]
        bv = g.bufferViews[a.bufferView]
        return np.frombuffer(bytes(blob), dt, count=a.count * n,
                             offset=(bv.byteOffset or 0) + (a.byteOffset or 0)).reshape(a.count, n)
    pos = raw(prim.attributes.POSITION, "<f4", 3).astype(np.float64)
    jt = raw(prim.attributes.JOINTS_0, "<u2", 4)
    ibm = raw(g.skins[0].inverseBindMatrices, "<f4", 16).reshape(-1, 4, 4).transpose(0, 2, 1).astype(np.float64)
    C = np.eye(4)
    C[:3, :3] = Rotation.from_euler("y", 30, degrees=True).as_matrix()
    C[:3, 3] = [0.3, -0.2, 0.5]
    pos2 = pos @ C[:3, :3].T + C[:3, 3]
    order = [g.skins[0].joints.index(j) for j in joints2]        # new slot -> old slot
    ibm2 = ibm[order] @ np.linalg.inv(C)
    if bad_pose:
        ibm2[0] = ibm2[0] @ np.array(
            [[1, 0, 0, 0.4], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    remap = np.argsort(order)                                    # old slot -> new slot
    jt2 = remap[jt.astype(np.int64)].astype(np.uint16)
    p2 = gl.Primitive(attributes=gl.Attributes(POSITION=_add(g, blob, pos2, gl.VEC3),
                                               JOINTS_0=_add(g, blob, jt2, gl.VEC4, gl.UNSIGNED_SHORT),
                                               WEIGHTS_0=prim.attributes.WEIGHTS_0),
                      indices=prim.indices, material=prim.material)
    g.meshes.append(gl.Mesh(name="Copy", primitives=[p2]))
    g.skins.append(gl.Skin(joints=list(joints2),
                           inverseBindMatrices=_add(g, blob, ibm2.transpose(0, 2, 1).reshape(-1, 16), gl.MAT4)))
    # A skinned node's own transform is ignored by glTF: give it one to prove it.
    g.nodes.append(gl.Node(name="CopyNode", mesh=1, skin=1, translation=[5.0, 0.0, 0.0]))
    g.nodes[1].children = list(g.nodes[1].children) + [len(g.nodes) - 1]
    g.buffers[0].byteLength = len(blob)
    g.set_binary_blob(bytes(blob))
    out = tmp_path / "two_skins.glb"
    g.save_binary(str(out))
    return out, len(pos)


def test_second_skin_over_the_same_bones_joins_the_mesh(tmp_path):
    path, V = _two_skin_file(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GltfWarning)
        a = read_gltf(path)
    one = read_gltf(data_file("gltf/RiggedSimple.glb"))
    assert a.skeleton.names == one.skeleton.names
    assert a.mesh.num_vertices == 2 * V
    np.testing.assert_allclose(a.mesh.positions[:V], one.mesh.positions, atol=0)
    tol = 1e-5 * a.mesh.size()
    m = next(iter(a.animations.values()))
    moved = 0.0
    for f in np.linspace(0, m.num_frames - 1, 5).round().astype(int):
        lp = None if m.local_pos is None else m.local_pos[f]
        p = skin_vertices(a.mesh, pose_skinning_matrices(a.mesh, m.local_rot[f], m.root_pos[f], lp))
        np.testing.assert_allclose(p[V:], p[:V], atol=tol)
        moved = max(moved, float(np.abs(p[:V] - a.mesh.positions[:V]).max()))
    # And the test can fail: the copy really moves with the bones.
    assert moved > 100 * tol


def test_skin_bound_in_another_pose_is_left_out_with_a_warning(tmp_path):
    path, V = _two_skin_file(tmp_path, bad_pose=True)
    with pytest.warns(GltfWarning, match="bound in another pose"):
        a = read_gltf(path)
    assert a.mesh.num_vertices == V


def test_skin_sharing_no_joint_is_another_character_left_out(tmp_path):
    # The second skin names only a node outside the first skin's joints.
    path, V = _two_skin_file(tmp_path, joints2=(4, 3))
    g = gl.GLTF2.load(str(path))
    g.nodes.append(gl.Node(name="OtherRoot"))
    g.scenes[0].nodes = list(g.scenes[0].nodes) + [len(g.nodes) - 1]
    g.skins[1].joints = [len(g.nodes) - 1]
    g.save_binary(str(path))
    with pytest.warns(GltfWarning, match=r"uses skins\[1\], not the loaded skins\[0\]; it is left out"):
        a = read_gltf(path)
    assert a.mesh.num_vertices == V and "OtherRoot" not in a.skeleton.names
