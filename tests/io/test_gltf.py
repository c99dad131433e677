"""glTF 2.0 / GLB loading: real Khronos samples and small files built here with pygltflib.

Every reference value is computed independently of morphplayer: node matrices
from the raw pygltflib nodes with scipy rotations, accessors read straight
from the binary blob, skinning by glTF's own formula ``sum_k w_k G_j IBM_j v``.
"""
from __future__ import annotations

import json
import time

import numpy as np
import pygltflib as gl
import pytest
from scipy.spatial.transform import Rotation, Slerp

from morphplayer.core.fk import fk, world_matrices
from morphplayer.core.skinning import skin_vertices, skinning_matrices
from morphplayer.core.quat import qangle
from morphplayer.errors import InputError
from morphplayer.io.gltf import GltfWarning, read_gltf
from tests.conftest import GLB_FILES, data_file

FOX_JOINTS = """_rootJoint b_Root_00 b_Hip_01 b_Spine01_02 b_Spine02_03 b_Neck_04 b_Head_05
b_RightUpperArm_06 b_RightForeArm_07 b_RightHand_08 b_LeftUpperArm_09 b_LeftForeArm_010
b_LeftHand_011 b_Tail01_012 b_Tail02_013 b_Tail03_014 b_LeftLeg01_015 b_LeftLeg02_016
b_LeftFoot01_017 b_LeftFoot02_018 b_RightLeg01_019 b_RightLeg02_020 b_RightFoot01_021
b_RightFoot02_022""".split()


# --------------------------------------------------------- independent reference
_DT = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_NC = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def raw_accessor(g, blob, i, native=False):
    """Accessor ``i`` read straight from the buffer, as float64 (or, with
    ``native``, a copy in the file's own component type)."""
    a = g.accessors[i]
    bv = g.bufferViews[a.bufferView]
    dt = np.dtype(_DT[a.componentType])
    n = _NC[a.type]
    stride = bv.byteStride or n * dt.itemsize
    arr = np.ndarray((a.count, n), dt, buffer=blob, offset=(bv.byteOffset or 0) + (a.byteOffset or 0),
                     strides=(stride, dt.itemsize))
    return arr.copy() if native else arr.astype(np.float64)


def local_matrix(node, trs=None):
    trs = trs or {}
    if node.matrix and not trs:
        return np.array(node.matrix, float).reshape(4, 4).T
    t = trs.get("translation", node.translation or [0, 0, 0])
    r = trs.get("rotation", node.rotation or [0, 0, 0, 1])  # xyzw, as scipy
    s = trs.get("scale", node.scale or [1, 1, 1])
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(r).as_matrix() * np.asarray(s)[None, :]
    m[:3, 3] = t
    return m


def node_worlds(g, overrides=None):
    overrides = overrides or {}
    parent = {c: i for i, n in enumerate(g.nodes) for c in (n.children or [])}
    out = {}

    def world(i):
        if i not in out:
            loc = local_matrix(g.nodes[i], overrides.get(i))
            out[i] = world(parent[i]) @ loc if i in parent else loc
        return out[i]

    for i in range(len(g.nodes)):
        world(i)
    return out


def gltf_skin(g, blob, worlds):
    """glTF's skinning of the first skinned mesh node (all primitives)."""
    node = next(n for n in g.nodes if n.skin is not None and n.mesh is not None)
    skin = g.skins[node.skin]
    ibm = raw_accessor(g, blob, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    jm = np.stack([worlds[j] @ ibm[k] for k, j in enumerate(skin.joints)])
    out = []
    for p in g.meshes[node.mesh].primitives:
        v = raw_accessor(g, blob, p.attributes.POSITION)
        j = raw_accessor(g, blob, p.attributes.JOINTS_0).astype(int)
        w = raw_accessor(g, blob, p.attributes.WEIGHTS_0)
        w = w / w.sum(1, keepdims=True)
        m = np.einsum("vk,vkij->vij", w, jm[j])
        out.append(np.einsum("vij,vj->vi", m[:, :3, :3], v) + m[:, :3, 3])
    return np.concatenate(out)


def load_real(name):
    p = data_file(f"gltf/{name}")
    g = gl.GLTF2().load(str(p))
    return p, g, g.binary_blob()


# ------------------------------------------------------------------ real files
@pytest.mark.parametrize("name", GLB_FILES)
def test_real_glb_loads_with_consistent_skin(name):
    p, g, _ = load_real(name)
    a = read_gltf(p)
    sk, m = a.skeleton, a.mesh
    assert m is not None and m.skeleton is sk
    assert set(int(n) for n in a.joint_nodes if n >= 0) >= set(g.skins[0].joints)
    assert np.all(sk.parents[1:] < np.arange(1, sk.num_joints)) and sk.parents[0] == -1
    assert m.triangles.dtype == np.int32 and m.triangles.max() < m.num_vertices
    assert m.joints.max() < sk.num_joints
    np.testing.assert_allclose(m.weights.sum(1), 1.0, atol=1e-6)
    assert len(a.animations) == len(g.animations) >= 1
    # Vertices carry weight only on skin joints, never on added ancestors.
    skin_idx = {k for k, n in enumerate(a.joint_nodes) if n in set(g.skins[0].joints)}
    assert set(np.unique(m.joints[m.weights > 0])) <= skin_idx


def test_fox_names_animations_and_texture():
    p, g, _ = load_real("Fox.glb")
    a = read_gltf(p)
    assert list(a.skeleton.names) == FOX_JOINTS
    assert list(a.animations) == ["Survey", "Walk", "Run"]
    assert a.mesh.texture.shape == (1024, 1024, 4) and a.mesh.texture.dtype == np.uint8
    assert a.mesh.uvs.shape == (a.mesh.num_vertices, 2)
    assert a.mesh.normals is None  # Fox has no NORMAL: flat shading is the renderer's job
    walk = a.animations["Walk"]
    # 22 frames over the clip's 0.7083 s, the last on its last key: about 30 fps
    assert walk.num_frames == int(round(0.7083333 * 30)) + 1
    assert walk.fps == pytest.approx(21 / 0.7083333, rel=1e-6) and walk.duration == pytest.approx(0.7083333, rel=1e-6)


def test_fox_walk_loops_without_a_pop():
    """Fox's Walk ends on the pose it starts with (its keys are 24 fps; read at
    30 fps its last frame must still be its last key).  Played looping, the
    fastest joint across the seam moves no faster than inside the clip."""
    p, _, _ = load_real("Fox.glb")
    walk = read_gltf(p, fps=30.0).animations["Walk"]
    assert np.degrees(qangle(walk.local_rot[0], walk.local_rot[-1])).max() < 1e-3
    dt = 1 / 240
    t = np.arange(0.0, 2 * walk.duration, dt)
    lr, _, _ = walk.sample(t, "loop")
    speed = np.degrees(qangle(lr[1:], lr[:-1])).max(axis=1) / dt     # deg/s of the fastest joint
    seam = np.abs(t[1:] - walk.duration) < 2 * dt
    assert speed[seam].max() <= 1.05 * speed[~seam].max()


def test_cesium_man_unnamed_joints_stable_names_and_texture():
    p, g, _ = load_real("CesiumMan.glb")
    a1, a2 = read_gltf(p), read_gltf(p)
    assert a1.skeleton.names == a2.skeleton.names
    assert list(a1.skeleton.names) == [f"joint_{n}" for n in a1.joint_nodes]
    assert list(a1.animations) == ["animation0"]
    assert a1.mesh.texture.shape[2] == 4 and a1.mesh.uvs is not None


@pytest.mark.parametrize("name", GLB_FILES)
def test_fk_rest_matches_gltf_world_matrices(name):
    p, g, _ = load_real(name)
    a = read_gltf(p)
    sk = a.skeleton
    F = world_matrices(*fk(sk, sk.rest_rot, sk.offsets[0]))
    W = node_worlds(g)
    size = sk.height()
    for k, n in enumerate(a.joint_nodes):
        # Joint scales of 1 +- 1e-6 (float32 exports) are not rotation: compare unit columns.
        rot = W[n][:3, :3] / np.linalg.norm(W[n][:3, :3], axis=0)
        np.testing.assert_allclose(F[k, :3, :3], rot, atol=1e-6, err_msg=sk.names[k])
        np.testing.assert_allclose(F[k, :3, 3], W[n][:3, 3], atol=1e-6 * size, err_msg=sk.names[k])
    # rest_rot is the node rotation (up to sign) below the folded root.
    for k in range(1, sk.num_joints):
        q = g.nodes[a.joint_nodes[k]].rotation or [0, 0, 0, 1]
        q = np.array(q)[[3, 0, 1, 2]]
        d = abs(np.dot(sk.rest_rot[k], q / np.linalg.norm(q)))
        assert d == pytest.approx(1.0, abs=1e-7)


@pytest.mark.parametrize("name", GLB_FILES)
def test_bind_pose_skinning_returns_vertices(name):
    p, g, blob = load_real(name)
    a = read_gltf(p)
    sk, m = a.skeleton, a.mesh
    tol = 1e-5 * m.size()
    # (1) The bind pose as a pose of the skeleton: world matrices inv(IB),
    # local transforms recovered from them, FK, skinning.
    bind = np.linalg.inv(m.inverse_bind)
    loc = bind.copy()
    loc[1:] = np.linalg.inv(bind[sk.parents[1:]]) @ bind[1:]
    q = Rotation.from_matrix(loc[:, :3, :3]).as_quat()[:, [3, 0, 1, 2]]
    wr, wp = fk(sk, q, loc[0, :3, 3], loc[:, :3, 3])
    S = skinning_matrices(wr, wp, m.inverse_bind)
    np.testing.assert_allclose(skin_vertices(m, S), m.positions, atol=tol)
    # (2) These four files are modelled in their bind pose: skinning at the
    # loaded rest pose gives the vertices back too, and FK @ IB = I.
    wr, wp = fk(sk, sk.rest_rot, sk.offsets[0])
    S = skinning_matrices(wr, wp, m.inverse_bind)
    np.testing.assert_allclose(S[..., :3, :3], np.broadcast_to(np.eye(3), S[..., :3, :3].shape), atol=1e-5)
    np.testing.assert_allclose(skin_vertices(m, S), m.positions, atol=tol)
    # (3) ...and our bind-pose vertices are where glTF puts them.
    np.testing.assert_allclose(m.positions, gltf_skin(g, blob, node_worlds(g)), atol=tol)


def _channel_keys(g, blob, anim):
    out = []
    for c in anim.channels:
        s = anim.samplers[c.sampler]
        out.append((c.target.node, c.target.path, raw_accessor(g, blob, s.input)[:, 0],
                    raw_accessor(g, blob, s.output)))
    return out


@pytest.mark.parametrize("name", GLB_FILES)
def test_animation_at_key_times_returns_key_values(name):
    """fps 120 puts every key of these files on a frame: frames == keys (LINEAR)."""
    p, g, blob = load_real(name)
    a = read_gltf(p, fps=120.0)
    sk = a.skeleton
    kidx = {int(n): k for k, n in enumerate(a.joint_nodes)}
    root_parent_world = node_worlds(g)
    par = {c: i for i, n in enumerate(g.nodes) for c in (n.children or [])}
    R0 = root_parent_world[par[a.joint_nodes[0]]] if a.joint_nodes[0] in par else np.eye(4)
    checked = 0
    for ai, anim in enumerate(g.animations):
        mo = list(a.animations.values())[ai]
        for node, path, times, vals in _channel_keys(g, blob, anim):
            if node not in kidx or path == "scale":
                continue
            k = kidx[node]
            f = np.rint(times * 120).astype(int)
            assert np.allclose(f, times * 120, atol=2e-3)
            if path == "rotation":
                q = vals[:, [3, 0, 1, 2]] / np.linalg.norm(vals, axis=1, keepdims=True)
                got = mo.local_rot[f, k]
                if k == 0:  # the root carries its ancestors' rotation
                    q = (Rotation.from_matrix(R0[:3, :3]) * Rotation.from_quat(vals)).as_quat()[:, [3, 0, 1, 2]]
                assert np.abs(np.abs(np.sum(got * q, axis=1)) - 1).max() < 1e-6
                # Motion.sample at the key times interpolates to the same values.
                lr, _, _ = mo.sample(times)
                assert np.abs(np.abs(np.sum(lr[:, k] * q, axis=1)) - 1).max() < 1e-5
            else:
                if k == 0:
                    want = vals @ R0[:3, :3].T + R0[:3, 3]
                    got = mo.root_pos[f]
                elif mo.local_pos is not None:
                    want, got = vals, mo.local_pos[f, k]
                else:  # translation equals rest: no local_pos needed
                    want, got = vals, np.broadcast_to(sk.offsets[k], vals.shape)
                np.testing.assert_allclose(got, want, atol=2e-5 * sk.height())
            checked += 1
    assert checked > 0


@pytest.mark.parametrize("name", GLB_FILES)
def test_animated_frame_skinning_matches_gltf(name):
    """Skinning our motion at a key frame equals glTF's formula on raw data."""
    p, g, blob = load_real(name)
    a = read_gltf(p, fps=24.0)
    anim = g.animations[0]
    mo = next(iter(a.animations.values()))
    keys = _channel_keys(g, blob, anim)
    times = keys[0][2]
    moved = 0.0
    for T in times[np.linspace(0, len(times) - 1, min(len(times), 4)).astype(int)]:
        over = {}
        for node, path, ts, vals in keys:
            i = int(np.argmin(np.abs(ts - T)))
            assert abs(ts[i] - T) < 1e-4
            over.setdefault(node, {})[path] = vals[i].tolist()
        want = gltf_skin(g, blob, node_worlds(g, over))
        f = int(round(T * 24))
        wr, wp = fk(a.skeleton, mo.local_rot[f], mo.root_pos[f], None if mo.local_pos is None else mo.local_pos[f])
        got = skin_vertices(a.mesh, skinning_matrices(wr, wp, a.mesh.inverse_bind))
        np.testing.assert_allclose(got, want, atol=1e-5 * a.mesh.size())
        moved = max(moved, np.abs(want - a.mesh.positions).max())
    assert moved > 1e-2 * a.mesh.size()  # the poses checked really differ from the bind pose


def test_fox_hip_translation_goes_to_local_pos():
    p, g, blob = load_real("Fox.glb")
    a = read_gltf(p)
    walk = a.animations["Walk"]
    hip = a.skeleton.joint("b_Hip_01")
    assert walk.local_pos is not None
    assert np.ptp(walk.local_pos[:, hip], axis=0).max() > 1.0
    np.testing.assert_allclose(walk.root_pos, np.broadcast_to(a.skeleton.offsets[0], walk.root_pos.shape))


def test_fox_load_time():
    """A guard against an order-of-magnitude regression (the figure itself is
    benchmarked): CPU time of this process, not wall time, so other work on a
    shared machine does not fail it (wall time reached 182 ms at load 8 for a
    read that takes ~20 ms of CPU)."""
    p = data_file("gltf/Fox.glb")
    read_gltf(p)
    best = min(_timed(lambda: read_gltf(p)) for _ in range(5))
    assert best < 0.25, f"Fox.glb took {best * 1000:.1f} ms of CPU"


def _timed(fn):
    t = time.process_time()
    fn()
    return time.process_time() - t


def test_truncated_glb_is_refused(tmp_path):
    src = data_file("gltf/Fox.glb").read_bytes()
    for n in (10, 100, len(src) // 2, len(src) - 4):
        bad = tmp_path / f"cut{n}.glb"
        bad.write_bytes(src[:n])
        with pytest.raises(InputError) as e:
            read_gltf(bad)
        assert str(bad) in str(e.value) and "truncated" in str(e.value)


# ------------------------------------------------------------ generated files
class Rig:
    """A tiny skinned rig built with pygltflib.

    nodes: 0 Armature (ancestor, TRS given) -> 1 Hip (joint) -> 2 Tip (joint),
    3 Body (mesh, skinned, child of Armature); a 12-vertex prism along the bone
    weighted from Hip to Tip.  IBM = inv(G_joint) @ G_mesh (the exporters'
    convention: rest pose = bind pose).
    """

    def __init__(self, anc=None, hip=None, tip_name="Tip", hip_name="Hip"):
        anc = anc or {}
        hip = hip or {}
        self.blob = bytearray()
        g = self.g = gl.GLTF2(asset=gl.Asset(version="2.0"), scene=0, scenes=[gl.Scene(nodes=[0])])
        g.nodes = [
            gl.Node(name="Armature", children=[1, 3], translation=anc.get("t", [0.5, 0.0, -1.0]),
                    rotation=anc.get("r", Rotation.from_euler("x", -90, degrees=True).as_quat().tolist()),
                    scale=anc.get("s", [1.0, 1.0, 1.0])),
            gl.Node(name=hip_name, children=[2], translation=hip.get("t", [0.0, 0.0, 1.0]),
                    rotation=hip.get("r", Rotation.from_euler("z", 20, degrees=True).as_quat().tolist()),
                    scale=hip.get("s", [1.0, 1.0, 1.0])),
            gl.Node(name=tip_name, translation=[0.0, 1.0, 0.0]),
            gl.Node(name="Body", mesh=0, skin=0),
        ]
        W = node_worlds(g)
        ys = np.array([0.0, 0.5, 1.0])
        ring = np.array([[0.1, 0, 0.1], [-0.1, 0, 0.1], [-0.1, 0, -0.1], [0.1, 0, -0.1]])
        wpos = np.concatenate([ring + [0, y, 0] for y in ys])
        # Mesh space: place it on the bone in world, then express in Body's space.
        bone = W[1]
        world = wpos @ bone[:3, :3].T + bone[:3, 3]
        self.positions = (np.linalg.inv(W[3]) @ np.c_[world, np.ones(len(world))].T).T[:, :3]
        tri = []
        for r in range(2):
            for c in range(4):
                a0, a1 = r * 4 + c, r * 4 + (c + 1) % 4
                tri += [[a0, a1, a1 + 4], [a0, a1 + 4, a0 + 4]]
        w1 = np.repeat(1.0 - ys / 1.0, 4)
        joints = np.zeros((12, 4), np.uint16)
        joints[:, 1] = 1
        weights = np.zeros((12, 4), np.float32)
        weights[:, 0], weights[:, 1] = w1, 1.0 - w1
        ibm = np.stack([np.linalg.inv(W[j]) @ W[3] for j in (1, 2)])
        acc = self.acc
        prim = gl.Primitive(attributes=gl.Attributes(
            POSITION=acc(self.positions, gl.VEC3), JOINTS_0=acc(joints, gl.VEC4, gl.UNSIGNED_SHORT),
            WEIGHTS_0=acc(weights, gl.VEC4)), indices=acc(np.array(tri, np.uint16).reshape(-1), gl.SCALAR,
                                                          gl.UNSIGNED_SHORT), material=0)
        g.meshes = [gl.Mesh(primitives=[prim])]
        g.materials = [gl.Material(pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorFactor=[0.2, 0.4, 0.6, 1.0]))]
        g.skins = [gl.Skin(joints=[1, 2], inverseBindMatrices=acc(ibm.transpose(0, 2, 1).reshape(-1, 16), gl.MAT4))]
        g.animations = []

    def acc(self, arr, typ, ctype=gl.FLOAT):
        dt = np.dtype(_DT[ctype])
        arr = np.ascontiguousarray(arr, dt)
        while len(self.blob) % 4:
            self.blob.append(0)
        self.g.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=arr.nbytes))
        self.blob += arr.tobytes()
        n = _NC[typ]
        count = arr.size // n
        kw = {}
        if typ == gl.SCALAR and ctype == gl.FLOAT:
            kw = dict(min=[float(arr.min())], max=[float(arr.max())])
        self.g.accessors.append(gl.Accessor(bufferView=len(self.g.bufferViews) - 1, componentType=ctype,
                                            count=count, type=typ, **kw))
        return len(self.g.accessors) - 1

    def animate(self, node, path, times, values, interp="LINEAR", name=None, new=True):
        """values: glTF layout, (K, C) or (3K, C) for CUBICSPLINE; rotations xyzw.
        new=False adds the channel to the last animation."""
        i = self.acc(np.asarray(times, np.float32), gl.SCALAR)
        o = self.acc(np.asarray(values, np.float32), gl.VEC4 if path == "rotation" else gl.VEC3)
        if new or not self.g.animations:
            self.g.animations.append(gl.Animation(name=name, samplers=[], channels=[]))
        an = self.g.animations[-1]
        an.samplers.append(gl.AnimationSampler(input=i, output=o, interpolation=interp))
        an.channels.append(gl.AnimationChannel(sampler=len(an.samplers) - 1,
                                               target=gl.AnimationChannelTarget(node=node, path=path)))

    def save_glb(self, path):
        self.g.buffers = [gl.Buffer(byteLength=len(self.blob))]
        self.g.set_binary_blob(bytes(self.blob))
        self.g.save_binary(str(path))
        return path

    def save_gltf(self, path, uri="rig.bin", bin_path=None):
        self.g.buffers = [gl.Buffer(byteLength=len(self.blob), uri=uri)]
        (bin_path or path.parent / uri).write_bytes(bytes(self.blob))
        path.write_text(self.g.to_json())
        return path


def test_generated_rig_folds_ancestor_and_skins_like_gltf(tmp_path):
    rig = Rig()
    rig.animate(1, "rotation", [0.0, 1.0], Rotation.from_euler("x", [[0], [60]], degrees=True).as_quat())
    p = rig.save_glb(tmp_path / "rig.glb")
    a = read_gltf(p, fps=10)
    sk = a.skeleton
    assert sk.names == ("Hip", "Tip") and list(a.joint_nodes) == [1, 2]
    W = node_worlds(rig.g)
    wr, wp = fk(sk, sk.rest_rot, sk.offsets[0])
    np.testing.assert_allclose(world_matrices(wr, wp), np.stack([W[1], W[2]]), atol=1e-6)
    np.testing.assert_allclose(a.mesh.base_color, [0.2, 0.4, 0.6, 1.0], atol=1e-7)
    # Frame 5 = t 0.5 s: slerp half way; compare with glTF's skinning formula.
    mo = a.animations["animation0"]
    r = Slerp([0, 1], Rotation.from_euler("x", [[0], [60]], degrees=True))(0.5).as_quat()
    want = gltf_skin(rig.g, bytes(rig.blob), node_worlds(rig.g, {1: {"rotation": r.tolist()}}))
    S = skinning_matrices(*fk(sk, mo.local_rot[5], mo.root_pos[5]), a.mesh.inverse_bind)
    np.testing.assert_allclose(skin_vertices(a.mesh, S), want, atol=1e-6)


def test_external_buffer_inside_folder_loads(tmp_path):
    (tmp_path / "bin").mkdir()
    p = Rig().save_gltf(tmp_path / "rig.gltf", uri="bin/rig%20data.bin", bin_path=tmp_path / "bin" / "rig data.bin")
    a = read_gltf(p)
    assert a.mesh.num_vertices == 12


@pytest.mark.parametrize("uri", ["../rig.bin", "sub/../../rig.bin", "/etc/passwd", "C:/x/rig.bin"])
def test_buffer_uri_outside_folder_is_refused(tmp_path, uri):
    inner = tmp_path / "inner"
    inner.mkdir()
    rig = Rig()
    rig.save_gltf(inner / "rig.gltf", uri=uri, bin_path=tmp_path / "rig.bin")
    with pytest.raises(InputError) as e:
        read_gltf(inner / "rig.gltf")
    assert str(inner / "rig.gltf") in str(e.value)
    assert "absolute" in str(e.value) or "escapes" in str(e.value)


def test_image_uri_outside_folder_is_refused(tmp_path):
    rig = Rig()
    rig.g.images = [gl.Image(uri="../tex.png")]
    rig.g.textures = [gl.Texture(source=0)]
    rig.g.materials[0].pbrMetallicRoughness.baseColorTexture = gl.TextureInfo(index=0)
    inner = tmp_path / "inner"
    inner.mkdir()
    from PIL import Image
    Image.new("RGBA", (2, 2)).save(tmp_path / "tex.png")
    p = rig.save_glb(inner / "rig.glb")
    with pytest.raises(InputError, match="escapes"):
        read_gltf(p)


def test_texture_decoded_from_data_uri(tmp_path):
    import base64
    import io
    from PIL import Image
    buf = io.BytesIO()
    img = np.zeros((2, 3, 3), np.uint8)
    img[0, 0] = (255, 0, 0)
    Image.fromarray(img).save(buf, format="PNG")
    rig = Rig()
    rig.g.images = [gl.Image(uri="data:image/png;base64," + base64.b64encode(buf.getvalue()).decode())]
    rig.g.textures = [gl.Texture(source=0)]
    rig.g.materials[0].pbrMetallicRoughness.baseColorTexture = gl.TextureInfo(index=0)
    a = read_gltf(rig.save_glb(tmp_path / "t.glb"))
    assert a.mesh.texture.shape == (2, 3, 4)
    assert tuple(a.mesh.texture[0, 0]) == (255, 0, 0, 255) and tuple(a.mesh.texture[1, 2]) == (0, 0, 0, 255)


def test_step_sampler(tmp_path):
    rig = Rig()
    vals = np.array([[0, 1, 0], [0, 2, 0], [0, 3, 0.5]], float)
    rig.animate(2, "translation", [0.0, 0.5, 1.0], vals, "STEP")
    a = read_gltf(rig.save_glb(tmp_path / "s.glb"), fps=10)
    mo = a.animations["animation0"]
    assert mo.num_frames == 11 and mo.local_pos is not None
    tip = a.skeleton.joint("Tip")
    want = vals[[0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 2]]
    np.testing.assert_allclose(mo.local_pos[:, tip], want, atol=1e-6)


def test_cubicspline_translation_and_rotation(tmp_path):
    t0, t1 = 0.0, 2.0  # dt = 2: the tangents must be scaled by it
    v = np.array([[0, 1, 0], [1, 2, -1]], float)
    a_in = np.array([[0, 0, 0], [2, -1, 0.5]], float)   # in-tangents
    b_out = np.array([[1, 0.5, 3], [0, 0, 0]], float)   # out-tangents
    rig = Rig()
    rig.animate(2, "translation", [t0, t1], np.stack([a_in, v, b_out], 1).reshape(-1, 3), "CUBICSPLINE")
    qv = Rotation.from_euler("y", [[0], [90]], degrees=True).as_quat()
    qa = np.array([[0, 0, 0, 0], [0.1, 0.2, 0.0, 0.0]])
    qb = np.array([[0.0, 0.3, 0.1, 0.0], [0, 0, 0, 0]])
    rig.g.animations[0].samplers.append(gl.AnimationSampler(
        input=rig.g.animations[0].samplers[0].input, interpolation="CUBICSPLINE",
        output=rig.acc(np.stack([qa, qv, qb], 1).reshape(-1, 4), gl.VEC4)))
    rig.g.animations[0].channels.append(gl.AnimationChannel(sampler=1, target=gl.AnimationChannelTarget(node=2, path="rotation")))
    a = read_gltf(rig.save_glb(tmp_path / "c.glb"), fps=10)
    mo = a.animations["animation0"]
    tip = a.skeleton.joint("Tip")
    for f in (3, 7, 15):
        u = (f / 10 - t0) / (t1 - t0)
        h = [2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2]
        dt = t1 - t0
        want = h[0] * v[0] + h[1] * dt * b_out[0] + h[2] * v[1] + h[3] * dt * a_in[1]
        np.testing.assert_allclose(mo.local_pos[f, tip], want, atol=1e-5)
        q = h[0] * qv[0] + h[1] * dt * qb[0] + h[2] * qv[1] + h[3] * dt * qa[1]
        q = (q / np.linalg.norm(q))[[3, 0, 1, 2]]
        assert abs(abs(np.dot(mo.local_rot[f, tip], q)) - 1) < 1e-6
    # At the keys: the key values.
    np.testing.assert_allclose(mo.local_pos[[0, 20], tip], v, atol=1e-6)


def test_linear_translation_between_keys_and_ancestor_animation(tmp_path):
    rig = Rig()
    rig.animate(0, "translation", [0.0, 1.0], [[0.5, 0, -1], [2.5, 0, -1]])  # the Armature moves
    rig.animate(1, "translation", [0.0, 1.0], [[0, 0, 1], [0, 0, 3]], new=False)  # the root joint
    a = read_gltf(rig.save_glb(tmp_path / "l.glb"), fps=4)
    mo = a.animations["animation0"]
    assert mo.local_pos is None  # only the root translates
    for f in range(5):
        u = f / 4
        W = node_worlds(rig.g, {0: {"translation": [0.5 + 2 * u, 0, -1]}, 1: {"translation": [0, 0, 1 + 2 * u]}})
        np.testing.assert_allclose(mo.root_pos[f], W[1][:3, 3], atol=1e-6)


def test_uniform_scales_are_exact_at_rest_and_in_motion(tmp_path):
    rig = Rig(anc={"s": [0.01, 0.01, 0.01]}, hip={"s": [2.0, 2.0, 2.0]})
    rig.animate(1, "rotation", [0.0, 1.0], Rotation.from_euler("x", [[0], [80]], degrees=True).as_quat())
    a = read_gltf(rig.save_glb(tmp_path / "sc.glb"), fps=2)
    sk = a.skeleton
    W = node_worlds(rig.g)
    wr, wp = fk(sk, sk.rest_rot, sk.offsets[0])
    np.testing.assert_allclose(wp, [W[1][:3, 3], W[2][:3, 3]], atol=1e-9)
    mo = a.animations["animation0"]
    r = Slerp([0, 1], Rotation.from_euler("x", [[0], [80]], degrees=True))(0.5).as_quat()
    for f, over in ((0, {1: {"rotation": [0, 0, 0, 1], "scale": [2, 2, 2]}}),
                    (1, {1: {"rotation": r.tolist(), "scale": [2, 2, 2]}})):
        want = gltf_skin(rig.g, bytes(rig.blob), node_worlds(rig.g, over))
        S = skinning_matrices(*fk(sk, mo.local_rot[f], mo.root_pos[f]), a.mesh.inverse_bind)
        np.testing.assert_allclose(skin_vertices(a.mesh, S), want, atol=1e-5 * a.mesh.size())


def test_non_uniform_scale_warns_but_rest_skinning_stays_exact(tmp_path):
    rig = Rig(hip={"s": [1.0, 2.0, 1.0]})
    with pytest.warns(GltfWarning, match="non-uniform"):
        a = read_gltf(rig.save_glb(tmp_path / "nu.glb"))
    S = skinning_matrices(*fk(a.skeleton, a.skeleton.rest_rot, a.skeleton.offsets[0]), a.mesh.inverse_bind)
    np.testing.assert_allclose(skin_vertices(a.mesh, S), gltf_skin(rig.g, bytes(rig.blob), node_worlds(rig.g)),
                               atol=1e-7)


def test_unnamed_and_duplicate_names_are_stable(tmp_path):
    rig = Rig(tip_name=None, hip_name="Body")  # "Body" is also the mesh node's name
    rig.g.nodes[3].name = None
    rig.g.nodes[0].children = [1, 3]
    p = rig.save_glb(tmp_path / "n.glb")
    n1, n2 = read_gltf(p).skeleton.names, read_gltf(p).skeleton.names
    assert n1 == n2 == ("Body", "joint_2")
    rig2 = Rig(tip_name="Hip")
    s = read_gltf(rig2.save_glb(tmp_path / "d.glb")).skeleton
    assert s.names == ("Hip", "Hip_2")


def test_joints_joined_by_non_joint_node_and_synthetic_root(tmp_path):
    # Skin of Tip only plus a joint under another top-level node: a synthetic root.
    rig = Rig()
    rig.g.nodes.append(gl.Node(name="Other", translation=[3.0, 0.0, 0.0]))
    rig.g.scenes[0].nodes = [0, 4]
    rig.g.skins[0].joints = [2, 4]
    a = read_gltf(rig.save_glb(tmp_path / "m.glb"))
    assert a.skeleton.names == ("__root__", "Tip", "Other")
    W = node_worlds(rig.g)
    wr, wp = fk(a.skeleton, a.skeleton.rest_rot, a.skeleton.offsets[0])
    np.testing.assert_allclose(wp[1:], [W[2][:3, 3], W[4][:3, 3]], atol=1e-9)
    # Skin of Armature's grandchild and Body: Armature joins them.
    rig = Rig()
    rig.g.skins[0].joints = [2, 3]
    a = read_gltf(rig.save_glb(tmp_path / "j.glb"))
    assert a.skeleton.names == ("Armature", "Hip", "Tip", "Body")
    assert list(a.skeleton.parents) == [-1, 0, 1, 0]


def test_channels_outside_skeleton_ignored_and_names(tmp_path):
    rig = Rig()
    rig.animate(3, "translation", [0.0, 1.0], [[0, 0, 0], [5, 5, 5]], name="Move")   # the mesh node
    rig.animate(2, "rotation", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 0, 1]], name="Move")
    rig.animate(2, "scale", [0.0, 1.0], [[1, 1, 1], [3, 3, 3]])   # applied (see test_gltf_scale)
    a = read_gltf(rig.save_glb(tmp_path / "o.glb"), fps=5)
    assert list(a.animations) == ["Move", "Move_1", "animation2"]
    assert a.animations["Move"].local_scale is None and a.animations["animation2"].local_scale is not None
    mo = a.animations["Move"]
    np.testing.assert_allclose(mo.local_rot, np.broadcast_to(a.skeleton.rest_rot, mo.local_rot.shape))
    np.testing.assert_allclose(mo.root_pos, np.broadcast_to(a.skeleton.offsets[0], mo.root_pos.shape))


@pytest.mark.parametrize("case", ["count", "view", "nan", "index", "joint", "times", "json", "node", "cycle",
                                  "loop", "skinjoint", "buflen"])
def test_malformed_files_raise_input_error(tmp_path, case):
    rig = Rig()
    rig.animate(1, "rotation", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 0, 1]])
    g = rig.g
    pos_acc = g.meshes[0].primitives[0].attributes.POSITION
    p = tmp_path / "bad.glb"
    msg = {"count": "out of bounds", "view": "runs past", "nan": "NaN", "index": "out of range",
           "joint": "skin has 2 joints", "times": "decrease", "json": "invalid JSON",
           "node": "out of range", "cycle": "two parents", "loop": "cycle of parents",
           "skinjoint": "out of range", "buflen": "truncated"}[case]
    if case == "count":
        g.accessors[pos_acc].count = 10**6
    elif case == "view":
        g.bufferViews[0].byteLength = len(rig.blob) + 64
    elif case == "nan":
        off = g.bufferViews[g.accessors[pos_acc].bufferView].byteOffset
        rig.blob[off + 4:off + 8] = np.float32(np.nan).tobytes()
    elif case == "index":
        ia = g.meshes[0].primitives[0].indices
        off = g.bufferViews[g.accessors[ia].bufferView].byteOffset
        rig.blob[off:off + 2] = np.uint16(500).tobytes()
    elif case == "joint":
        ja = g.meshes[0].primitives[0].attributes.JOINTS_0
        off = g.bufferViews[g.accessors[ja].bufferView].byteOffset
        rig.blob[off:off + 2] = np.uint16(7).tobytes()
    elif case == "times":
        ta = g.animations[0].samplers[0].input
        off = g.bufferViews[g.accessors[ta].bufferView].byteOffset
        rig.blob[off:off + 8] = np.array([1.0, 0.5], np.float32).tobytes()
    elif case == "json":
        p = tmp_path / "bad.gltf"
        rig.save_gltf(p)
        p.write_text(p.read_text().replace('"nodes"', '"nodes" [', 1))
    elif case == "node":
        g.nodes[2].children = [99]
    elif case == "cycle":
        g.nodes[2].children = [1]
    elif case == "loop":
        g.nodes += [gl.Node(name="L1", children=[5]), gl.Node(name="L2", children=[4])]
    elif case == "skinjoint":
        g.skins[0].joints = [1, 42]
    elif case == "buflen":
        rig.save_glb(p)
        js = json.loads(g.to_json())
        js["buffers"][0]["byteLength"] = len(rig.blob) + 100
        _write_glb(p, js, bytes(rig.blob))
    if case not in ("json", "buflen"):
        rig.save_glb(p)
    with pytest.raises(InputError, match=msg) as e:
        read_gltf(p)
    assert str(e.value).startswith(str(p))
    if case == "json":
        assert e.value.line == 1


def _write_glb(path, js, blob):
    import struct
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(j), 0x4E4F534A) + j + struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)


def test_not_gltf_and_bad_fps(tmp_path):
    p = tmp_path / "x.glb"
    p.write_bytes(b"hello world, not a model")
    with pytest.raises(InputError):
        read_gltf(p)
    good = Rig().save_glb(tmp_path / "g.glb")
    with pytest.raises(InputError, match="fps"):
        read_gltf(good, fps=0)
    js = json.loads(Rig().g.to_json())
    js["asset"]["version"] = "1.0"
    (tmp_path / "v1.gltf").write_text(json.dumps(js))
    with pytest.raises(InputError, match="version"):
        read_gltf(tmp_path / "v1.gltf")


def test_load_motion_contract(tmp_path):
    from morphplayer.io.load import load_motion
    p = data_file("gltf/Fox.glb")
    m = load_motion(f"{p}#Run", fps=24)
    # about 24 fps, fitted so the frames span the clip's 1.1583 s exactly
    assert m.name == "Run" and m.fps == pytest.approx(24, rel=0.02) and m.skeleton.num_joints == 24
    assert m.duration == pytest.approx(1.1583333, rel=1e-6)
    with pytest.raises(InputError, match="no animation named"):
        load_motion(f"{p}#Nope")


def test_static_meshes_of_unskinned_nodes_in_world_space(tmp_path):
    rig = Rig()
    prim = rig.g.meshes[0].primitives[0]
    rig.g.meshes.append(gl.Mesh(name="Prop", primitives=[gl.Primitive(
        attributes=gl.Attributes(POSITION=prim.attributes.POSITION), indices=prim.indices, material=0)]))
    rig.g.nodes.append(gl.Node(name="PropNode", mesh=1, translation=[0, 0, 2],
                               rotation=Rotation.from_euler("y", 90, degrees=True).as_quat().tolist(),
                               scale=[1, 3, 1]))
    rig.g.nodes[0].children = [1, 3, 4]
    a = read_gltf(rig.save_glb(tmp_path / "p.glb"))
    assert len(a.static_meshes) == 1 and a.static_meshes[0].name == "Prop"
    W = node_worlds(rig.g)[4]
    v = raw_accessor(rig.g, bytes(rig.blob), prim.attributes.POSITION)
    np.testing.assert_allclose(a.static_meshes[0].positions, v @ W[:3, :3].T + W[:3, 3], atol=1e-6)
    assert a.static_meshes[0].normals is None
    np.testing.assert_allclose(a.static_meshes[0].color, [0.2, 0.4, 0.6, 1.0], atol=1e-7)


def test_file_without_skin_gives_node_skeleton_and_static_mesh(tmp_path):
    rig = Rig()
    rig.g.skins = []
    rig.g.nodes[3].skin = None
    rig.g.meshes[0].primitives[0].attributes.JOINTS_0 = None
    rig.g.meshes[0].primitives[0].attributes.WEIGHTS_0 = None
    rig.animate(1, "rotation", [0.0, 1.0], Rotation.from_euler("x", [[0], [30]], degrees=True).as_quat())
    a = read_gltf(rig.save_glb(tmp_path / "ns.glb"), fps=10)
    assert a.mesh is None and len(a.static_meshes) == 1
    assert a.skeleton.names == ("Armature", "Hip", "Tip", "Body")
    mo = a.animations["animation0"]
    want = Rotation.from_euler("x", 30, degrees=True).as_quat()[[3, 0, 1, 2]]
    assert abs(abs(np.dot(mo.local_rot[10, 1], want)) - 1) < 1e-7
