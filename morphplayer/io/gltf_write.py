"""Writing skeletons, animations and skinned meshes as binary glTF 2.0 (GLB).

What goes in (glTF 2.0 spec section names in brackets):
- one node per joint [nodes]: the joint's name, its rest TRS (translation =
  offset, rotation = rest rotation); children as in the skeleton; the root
  joint and the mesh node are the scene's roots;
- a skin [skins] listing the joint nodes in skeleton order (so ``JOINTS_0``
  indices are our joint indices) with inverse bind matrices, written even
  without a mesh so readers can find the skeleton;
- the mesh [meshes]: ``POSITION`` (with the min/max the spec requires),
  ``NORMAL``, ``TEXCOORD_0``, ``JOINTS_n``/``WEIGHTS_n`` (4 influences a
  set), 16- or 32-bit indices, and a PBR material whose ``baseColorFactor``
  is the mesh's base colour (plus its texture, as an embedded PNG, if any);
- one animation per motion [animations], LINEAR samplers on one time
  accessor (with min/max): rotation channels for every joint, translation
  for the root and any joint whose translation the motion animates.

Conventions converted once here: our quaternions are w x y z, glTF's x y z w;
our matrices are row-major acting on column vectors, glTF stores the same
matrices column-major, i.e. our ``M.T`` in row-major memory order.  Data is
float32.  Quaternion tracks are made sign-continuous (each key in the same
hemisphere as the previous), since an interpolator between ``q`` and ``-q``
would otherwise spin the long way.  Output is deterministic (no timestamps,
fixed key order) and written atomically.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..core.fk import world_matrices
from ..core.motion import Motion
from ..core.skeleton import Skeleton
from ..errors import atomic_write

__all__ = ["write_glb", "glb_bytes"]

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class _Blob:
    """The binary chunk being built, with one bufferView per accessor."""

    def __init__(self, gltf):
        self.g = gltf
        self.data = bytearray()

    def view(self, raw: bytes, target=None) -> int:
        import pygltflib as gl
        self.data += b"\0" * (-len(self.data) % 4)     # 4-byte alignment for every view
        bv = gl.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target)
        self.data += raw
        self.g.bufferViews.append(bv)
        return len(self.g.bufferViews) - 1

    def accessor(self, arr: np.ndarray, ctype: int, ncomp: int, *, target=None,
                 minmax: bool = False, normalized: bool = False) -> int:
        import pygltflib as gl
        dt = {FLOAT: "<f4", UBYTE: "u1", USHORT: "<u2", UINT: "<u4"}[ctype]
        a = np.ascontiguousarray(np.asarray(arr).astype(dt, copy=False)).reshape(-1, ncomp)
        acc = gl.Accessor(bufferView=self.view(a.tobytes(), target), byteOffset=0, componentType=ctype,
                          count=int(a.shape[0]), type=_TYPES[ncomp], normalized=True if normalized else None)
        if minmax:
            # Exact float32 values as doubles: validators compare them bit for bit.
            acc.min = [float(x) for x in a.min(axis=0)]
            acc.max = [float(x) for x in a.max(axis=0)]
        self.g.accessors.append(acc)
        return len(self.g.accessors) - 1


def _xyzw(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, np.float64)[..., [1, 2, 3, 0]]


def _continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along axis 0 so consecutive quaternions have a non-negative dot."""
    q = np.asarray(q, np.float64)
    if len(q) < 2:
        return q
    d = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([[1.0], np.cumprod(np.where(d < 0.0, -1.0, 1.0))])
    return q * flips[:, None]


def _unit32(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, np.float64)
    return (q / np.linalg.norm(q, axis=-1, keepdims=True)).astype(np.float32)


def _motions(motions) -> list:
    if motions is None:
        return []
    if isinstance(motions, Motion):
        motions = [motions]
    if isinstance(motions, dict):
        return list(motions.items())
    out, seen = [], set()
    for i, m in enumerate(motions):
        name = m.name or f"Animation{i}"
        while name in seen:
            name += "_"
        seen.add(name)
        out.append((name, m))
    return out


def add_skinned_mesh(g, blob, mesh, skin: int, J: int) -> int:
    """Add ``mesh`` (a :class:`~morphplayer.core.skinning.SkinnedMesh`, its
    ``joints`` indexing skin ``skin``'s ``J`` joints) with its material (and
    texture) to ``g``; returns its new node (a scene root to the caller)."""
    import pygltflib as gl
    pos = np.asarray(mesh.positions, np.float32)
    V = pos.shape[0]
    attrs = gl.Attributes(POSITION=blob.accessor(pos, FLOAT, 3, target=ARRAY_BUFFER, minmax=True))
    if mesh.normals is not None:
        n = np.asarray(mesh.normals, np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        attrs.NORMAL = blob.accessor(n, FLOAT, 3, target=ARRAY_BUFFER)
    if mesh.uvs is not None:
        attrs.TEXCOORD_0 = blob.accessor(mesh.uvs, FLOAT, 2, target=ARRAY_BUFFER)
    jt = np.asarray(mesh.joints, np.int64).reshape(V, -1)
    wt = np.asarray(mesh.weights, np.float32).reshape(V, -1)
    sets = -(-jt.shape[1] // 4)
    pad = sets * 4 - jt.shape[1]
    jt = np.pad(jt, ((0, 0), (0, pad)))
    wt = np.pad(wt, ((0, 0), (0, pad)))
    jt = np.where(wt > 0.0, jt, 0)           # unused slots: joint 0, weight 0
    jtype = UBYTE if J <= 256 else USHORT
    for s in range(sets):
        setattr(attrs, f"JOINTS_{s}", blob.accessor(jt[:, 4 * s:4 * s + 4], jtype, 4, target=ARRAY_BUFFER))
        setattr(attrs, f"WEIGHTS_{s}", blob.accessor(wt[:, 4 * s:4 * s + 4], FLOAT, 4, target=ARRAY_BUFFER))
    tri = np.asarray(mesh.triangles, np.int64).reshape(-1)
    itype = USHORT if V < 65535 else UINT
    indices = blob.accessor(tri, itype, 1, target=ELEMENT_ARRAY_BUFFER)
    color = [float(x) for x in np.asarray(mesh.base_color, np.float64).reshape(-1)[:4]]
    color += [1.0] * (4 - len(color))
    pbr = gl.PbrMetallicRoughness(baseColorFactor=color, metallicFactor=0.0, roughnessFactor=0.8)
    if mesh.texture is not None and mesh.uvs is not None:
        from PIL import Image
        buf = io.BytesIO()
        Image.fromarray(np.asarray(mesh.texture, np.uint8)).save(buf, format="PNG", optimize=False)
        g.images = (g.images or []) + [gl.Image(bufferView=blob.view(buf.getvalue()), mimeType="image/png")]
        g.samplers = (g.samplers or []) + [gl.Sampler(magFilter=9729, minFilter=9987, wrapS=10497, wrapT=10497)]
        g.textures = (g.textures or []) + [gl.Texture(source=len(g.images) - 1, sampler=len(g.samplers) - 1)]
        pbr.baseColorTexture = gl.TextureInfo(index=len(g.textures) - 1)
    g.materials = (g.materials or []) + [gl.Material(name=(mesh.name or "material"), pbrMetallicRoughness=pbr,
                                                     alphaMode="BLEND" if color[3] < 1.0 else None)]
    g.meshes = (g.meshes or []) + [gl.Mesh(name=mesh.name or "mesh", primitives=[
        gl.Primitive(attributes=attrs, indices=indices, material=len(g.materials) - 1, mode=4)])]
    g.nodes.append(gl.Node(name=mesh.name or "mesh", mesh=len(g.meshes) - 1, skin=skin))
    return len(g.nodes) - 1


def glb_bytes(skeleton: Skeleton, motions=None, mesh=None, *, name: str = "", extra=None) -> bytes:
    """The GLB file contents (see :func:`write_glb`); ``extra(g, blob,
    scene_nodes)``, if given, adds more (nodes, meshes, animations) before
    the buffer is closed (:mod:`.gltf_transition`)."""
    import pygltflib as gl

    J = skeleton.num_joints
    g = gl.GLTF2(asset=gl.Asset(version="2.0", generator="morphplayer"))
    g.scenes, g.nodes, g.accessors, g.bufferViews = [], [], [], []
    blob = _Blob(g)

    kids = [[] for _ in range(J)]
    for j in range(1, J):
        kids[int(skeleton.parents[j])].append(j)
    # End sites become extra leaf nodes after the joints (not skin joints), so
    # the tips of heads, fingers and toes survive a round trip through glTF.
    ends = [[] for _ in range(J)]
    for e, p in enumerate(skeleton.end_parents):
        ends[int(p)].append(J + e)
    for j in range(J):
        q = _xyzw(skeleton.rest_rot[j])
        node = gl.Node(name=skeleton.names[j], translation=[float(x) for x in skeleton.offsets[j]],
                       children=(kids[j] + ends[j]) or None)
        if not np.allclose(q, (0.0, 0.0, 0.0, 1.0), atol=0.0, rtol=0.0):
            node.rotation = [float(x) for x in _unit32(q)]
        g.nodes.append(node)
    for e, p in enumerate(skeleton.end_parents):
        g.nodes.append(gl.Node(name=f"{skeleton.names[int(p)]}_end",
                               translation=[float(x) for x in skeleton.end_offsets[e]]))

    if mesh is not None and mesh.skeleton.num_joints != J:
        raise ValueError(f"mesh is bound to {mesh.skeleton.num_joints} joints, skeleton has {J}")
    if mesh is not None and mesh.inverse_bind is not None:
        inv_bind = np.asarray(mesh.inverse_bind, np.float64)
    else:
        inv_bind = np.linalg.inv(world_matrices(*skeleton.rest_world()))
    ibm = blob.accessor(np.transpose(inv_bind, (0, 2, 1)), FLOAT, 16)   # column-major
    g.skins = [gl.Skin(name=name or "skin", inverseBindMatrices=ibm, joints=list(range(J)), skeleton=0)]
    scene_nodes = [0]

    if mesh is not None:
        scene_nodes.append(add_skinned_mesh(g, blob, mesh, 0, J))

    anims = []
    for aname, m in _motions(motions):
        if m.skeleton.num_joints != J or tuple(m.skeleton.names) != tuple(skeleton.names):
            raise ValueError(f"animation {aname!r} is for another skeleton")
        if m.num_frames < 1:
            continue
        times = (np.arange(m.num_frames) / m.fps).astype(np.float32)
        if m.num_frames > 1 and not np.all(np.diff(times) > 0):
            raise ValueError(f"animation {aname!r}: too many frames for float32 key times")
        t_acc = blob.accessor(times, FLOAT, 1, minmax=True)
        samplers, channels = [], []

        def add(node, path, values, ncomp):
            samplers.append(gl.AnimationSampler(input=t_acc, output=blob.accessor(values, FLOAT, ncomp),
                                                interpolation="LINEAR"))
            channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                                target=gl.AnimationChannelTarget(node=node, path=path)))

        trans = m.translations()
        moving = np.zeros(J, bool)
        moving[0] = True
        moving |= m.translated_joints()
        for j in range(J):
            if moving[j]:
                add(j, "translation", trans[:, j], 3)
            add(j, "rotation", _unit32(_continuous(_xyzw(m.local_rot[:, j]))), 4)
        anims.append(gl.Animation(name=aname, samplers=samplers, channels=channels))
    g.animations = anims
    if extra is not None:
        extra(g, blob, scene_nodes)

    g.scenes = [gl.Scene(name=name or "scene", nodes=scene_nodes)]
    g.scene = 0
    blob.data += b"\0" * (-len(blob.data) % 4)
    g.buffers = [gl.Buffer(byteLength=len(blob.data))]
    g.set_binary_blob(bytes(blob.data))
    return b"".join(g.save_to_bytes())


def write_glb(path, skeleton: Skeleton, motions=None, mesh=None, *, name: str = "") -> None:
    """Write ``skeleton`` (rest pose), ``motions`` and ``mesh`` as a GLB file.

    motions: ``{name: Motion}``, a list of motions (named by ``Motion.name``,
    else ``Animation{i}``), a single Motion, or None; every motion must be of
    ``skeleton`` (same joint names and order).  mesh: a
    :class:`~morphplayer.core.skinning.SkinnedMesh` bound to ``skeleton``, or None.
    Written atomically (temporary file, then rename).
    """
    data = glb_bytes(skeleton, motions, mesh, name=name)
    with atomic_write(Path(path), "wb") as f:
        f.write(data)
