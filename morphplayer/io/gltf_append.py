"""Add a retargeted animation to an existing glTF / GLB (``retarget -o OUT.glb``).

``append_animation(src_path, out_path, motion, joint_nodes, name=None)``
writes ``out_path`` (GLB, or a ``.gltf`` holding its one buffer as a data:
URI; either is self-contained: external buffers and images are embedded):
the source file with every buffer, mesh,
skin, material and animation kept, plus one new animation that plays
``motion`` on the file's skeleton, so an engine or Blender plays it.

How the motion maps onto nodes (the inverse of :mod:`.gltf`'s reading):
- every joint with a glTF node gets a LINEAR ``rotation`` channel with its
  local rotations (xyzw float32, signs made continuous so no engine takes the
  long way between keys);
- the *top* joint (the skeleton root, or each child of a synthetic
  ``__root__``) was read with its non-joint ancestors' transform ``G`` folded
  in; its channels are ``inv(G) o (its transform in skeleton space)`` and it
  also gets a ``translation`` channel (the root motion);
- joints whose translation the motion animates (``local_pos``: the body root
  of a skeleton whose joint 0 sits on the floor, as Fox's hip) get a
  ``translation`` channel, divided by the uniform scale of the parent's world
  transform (the reader bakes that scale into offsets);
- morph-target weights (``motion.morph_weights``, given the mesh's slots)
  get a ``weights`` channel on each mesh node with targets;
- joints whose translation or scale another animation of the file animates get
  constant channels holding their rest value, so playing this clip after that
  one does not keep a stale pose in engines that leave untargeted properties
  as they were.

Validity: one bufferView per accessor, 4-byte aligned, inside the buffer;
inputs strictly increasing, with ``min``/``max`` (outputs have them too).
Written atomically.  Only ``.glb``/``.gltf`` sources (a BVH target has no mesh
to carry an animation: the command refuses ``.glb`` output for it).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..core.motion import Motion
from ..core.quat import qconj, qmul, qrot, mat3_to_quat, qcanon
from ..errors import InputError, atomic_write

__all__ = ["append_animation", "unique_animation_name"]

_FLOAT = 5126


def _node_matrix(node) -> np.ndarray:
    if node.matrix is not None and len(node.matrix) == 16:
        return np.asarray(node.matrix, np.float64).reshape(4, 4).T  # glTF is column-major
    t = np.asarray(node.translation if node.translation is not None else (0, 0, 0), np.float64)
    r = np.asarray(node.rotation if node.rotation is not None else (0, 0, 0, 1), np.float64)
    s = np.asarray(node.scale if node.scale is not None else (1, 1, 1), np.float64)
    from ..core.transforms import compose_trs
    return compose_trs(t, r[[3, 0, 1, 2]], s)


def _matrix_to_trs(gltf, n: int, path, name: str) -> None:
    """Animations may only target TRS nodes: turn a joint node's matrix into the
    same transform as translation/rotation/scale (refusing shear, which TRS
    cannot hold)."""
    node = gltf.nodes[n]
    if node.matrix is None:
        return
    M = np.asarray(node.matrix, np.float64).reshape(4, 4).T
    if not np.allclose(M[3], (0, 0, 0, 1)):
        raise InputError(path, f"joint node {n} ({name!r}) has a projective matrix")
    L = M[:3, :3]
    sc = np.linalg.norm(L, axis=0)
    if np.any(sc < 1e-12):
        raise InputError(path, f"joint node {n} ({name!r}) has a singular matrix")
    R = L / sc
    if np.linalg.det(R) < 0:
        sc[0], R[:, 0] = -sc[0], -R[:, 0]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5):
        raise InputError(path, f"joint node {n} ({name!r}) has a sheared matrix, which animations cannot target")
    q = mat3_to_quat(R)
    node.matrix = None
    node.translation = [float(x) for x in M[:3, 3]]
    node.rotation = [float(q[1]), float(q[2]), float(q[3]), float(q[0])]
    node.scale = [float(x) for x in sc]


def _parent_world(gltf, node_index: int) -> np.ndarray:
    """World matrix (4x4, row-major, column vectors) of a node's parent chain."""
    parent = {}
    for i, n in enumerate(gltf.nodes):
        for c in n.children or []:
            parent[c] = i
    G = np.eye(4)
    p = parent.get(node_index)
    chain = []
    while p is not None:
        chain.append(p)
        p = parent.get(p)
    for p in reversed(chain):
        G = G @ _node_matrix(gltf.nodes[p])
    return G


def unique_animation_name(gltf, name: str) -> str:
    """``name``, or ``name_2``, ``name_3``... if an animation already has it (an
    unnamed animation ``i`` counts as ``animation<i>``, as the reader names it)."""
    used = {a.name or f"animation{i}" for i, a in enumerate(gltf.animations or [])}
    if name not in used:
        return name
    k = 2
    while f"{name}_{k}" in used:
        k += 1
    return f"{name}_{k}"


def _continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions ``(F, 4)`` with signs flipped so consecutive keys have a positive dot."""
    q = qcanon(q[:1]) if q.shape[0] == 1 else q
    step = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0.0, -1.0, 1.0)
    sign = np.concatenate([[1.0], np.cumprod(step)])
    return q * sign[:, None]


def append_animation(src_path, out_path, motion: Motion, joint_nodes, name: str | None = None,
                     morph_slots=None) -> str:
    """Write ``out_path`` = ``src_path`` plus ``motion`` as a new animation; returns its name.

    ``joint_nodes (J,)``: the glTF node of each joint of ``motion.skeleton``
    (``GltfAsset.joint_nodes``; -1 for a synthetic root).  ``morph_slots``:
    the target mesh's ``MorphTargets.slots`` (``{mesh node: (first,
    count)}``); with it, ``motion.morph_weights (F, T)`` become one LINEAR
    ``weights`` channel per mesh node (its ``count`` weights a key).
    """
    import pygltflib

    src_path = Path(src_path)
    try:
        # By content, not suffix: pygltflib reads only ``.glb`` as binary,
        # and a ``.vrm``/``.vrma`` is a GLB too.
        with open(src_path, "rb") as fh:
            is_glb = fh.read(4) == b"glTF"
        g = pygltflib.GLTF2()
        gltf = g.load_binary(str(src_path)) if is_glb else g.load_json(str(src_path))
    except Exception as e:  # pygltflib raises assorted errors on bad files
        raise InputError(src_path, f"cannot read as glTF: {e}") from None
    if gltf is None:
        raise InputError(src_path, "cannot read as glTF")
    skel = motion.skeleton
    J, F = skel.num_joints, motion.num_frames
    joint_nodes = np.asarray(joint_nodes, np.int64)
    if joint_nodes.shape != (J,):
        raise ValueError(f"joint_nodes has {joint_nodes.shape} entries for {J} joints")
    if np.any(joint_nodes >= len(gltf.nodes)):
        raise InputError(src_path, "the skeleton does not belong to this file (joint node out of range)")
    for n in joint_nodes[joint_nodes >= 0].tolist():
        _matrix_to_trs(gltf, n, src_path, skel.names[int(np.nonzero(joint_nodes == n)[0][0])])

    # Per-node channels: node -> {"rotation": (F,4) wxyz, "translation": (F,3), "scale": (F,3)}
    chans: dict[int, dict] = {}
    synthetic = joint_nodes[0] < 0
    tops = [int(c) for c in np.nonzero(skel.parents == 0)[0]] if synthetic else [0]
    for j in range(J):
        if joint_nodes[j] >= 0 and j not in tops:
            chans.setdefault(int(joint_nodes[j]), {})["rotation"] = motion.local_rot[:, j]
    trans = motion.translations()
    for j in tops:
        # The joint's transform in skeleton space, then unfold its ancestors.
        if synthetic:
            q = qmul(motion.local_rot[:, 0], motion.local_rot[:, j])
            p = motion.root_pos + qrot(motion.local_rot[:, 0], trans[:, j])
        else:
            q, p = motion.local_rot[:, 0], motion.root_pos
        G = _parent_world(gltf, int(joint_nodes[j]))
        lin = G[:3, :3]
        sc = np.cbrt(abs(np.linalg.det(lin)))
        Ginv = np.linalg.inv(G)
        qa = mat3_to_quat(lin / sc) if sc > 0 else np.array([1.0, 0, 0, 0])
        chans.setdefault(int(joint_nodes[j]), {})["rotation"] = qmul(qconj(qa)[None], q)
        chans[int(joint_nodes[j])]["translation"] = p @ Ginv[:3, :3].T + Ginv[:3, 3]
    # Animated translations of other joints (the body root of a skeleton whose
    # joint 0 sits on the floor): node space is the parent's, without its scale.
    if motion.local_pos is not None:
        moving = motion.translated_joints()
        for j in np.nonzero(moving)[0]:
            if j in tops or joint_nodes[j] < 0:
                continue
            Gp = _parent_world(gltf, int(joint_nodes[j]))
            sigma = np.cbrt(abs(np.linalg.det(Gp[:3, :3]))) or 1.0
            chans.setdefault(int(joint_nodes[j]), {})["translation"] = motion.local_pos[:, j] / sigma
    # Rest-valued channels where other animations animate translation/scale.
    for an in gltf.animations or []:
        for ch in an.channels or []:
            n, path = ch.target.node, ch.target.path
            if n is None or path not in ("translation", "scale") or n not in set(joint_nodes.tolist()):
                continue
            c = chans.setdefault(int(n), {})
            if path in c:
                continue
            node = gltf.nodes[n]
            rest = node.translation if path == "translation" else node.scale
            rest = (0.0, 0.0, 0.0) if rest is None and path == "translation" else (rest or (1.0, 1.0, 1.0))
            c[path] = np.broadcast_to(np.asarray(rest, np.float64), (F, 3))

    times = (np.arange(F, dtype=np.float64) / motion.fps).astype(np.float32)
    if F > 1 and not np.all(np.diff(times) > 0):
        raise InputError(out_path, f"{F} frames at {motion.fps} fps do not give increasing float32 key times")
    # --- binary data and accessors
    if len(gltf.buffers) > 1 or any(b.uri is not None for b in gltf.buffers):
        # A .gltf with external or data-URI buffers: flatten them into one GLB buffer first.
        with warnings.catch_warnings():   # "will leave rig.bin orphaned": the source is only read
            warnings.simplefilter("ignore")
            gltf.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)
    if not gltf.buffers:
        gltf.buffers = [pygltflib.Buffer(byteLength=0)]
    blob = bytearray(gltf.binary_blob() or b"")
    bufs = gltf.buffers[0]
    _embed_images(gltf, blob, src_path)
    for acc in gltf.accessors or []:
        # pygltflib defaults byteOffset to 0; without a bufferView (a sparse
        # accessor over zeros) the spec forbids it (UNSATISFIED_DEPENDENCY).
        if acc.bufferView is None and not acc.byteOffset:
            acc.byteOffset = None

    def add_accessor(arr: np.ndarray, kind: str) -> int:
        data = np.ascontiguousarray(arr, dtype=np.float32)
        while len(blob) % 4:
            blob.append(0)
        view = pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=data.nbytes)
        blob.extend(data.tobytes())
        gltf.bufferViews.append(view)
        flat = data.reshape(data.shape[0], -1)
        acc = pygltflib.Accessor(bufferView=len(gltf.bufferViews) - 1, byteOffset=0, componentType=_FLOAT,
                                 count=int(data.shape[0]), type=kind,
                                 min=[float(x) for x in flat.min(0)], max=[float(x) for x in flat.max(0)])
        gltf.accessors.append(acc)
        return len(gltf.accessors) - 1

    anim_name = unique_animation_name(gltf, name or motion.name or "retargeted")
    t_acc = add_accessor(times[:, None], "SCALAR")
    samplers, channels = [], []
    for node in sorted(chans):
        for path in ("translation", "rotation", "scale"):
            if path not in chans[node]:
                continue
            v = chans[node][path]
            if path == "rotation":
                v = _continuous(v / np.linalg.norm(v, axis=-1, keepdims=True))[:, [1, 2, 3, 0]]  # -> xyzw
                acc = add_accessor(v, "VEC4")
            else:
                acc = add_accessor(v, "VEC3")
            samplers.append(pygltflib.AnimationSampler(input=t_acc, output=acc, interpolation="LINEAR"))
            channels.append(pygltflib.AnimationChannel(
                sampler=len(samplers) - 1, target=pygltflib.AnimationChannelTarget(node=node, path=path)))
    if morph_slots and motion.morph_weights is not None:
        mw = np.asarray(motion.morph_weights, np.float64)
        for node in sorted(morph_slots):
            first, n = morph_slots[node]
            if not (0 <= int(node) < len(gltf.nodes)) or first + n > mw.shape[1]:
                raise ValueError(f"morph slots {node}: {(first, n)} do not fit this file and clip")
            acc = add_accessor(mw[:, first:first + n].reshape(-1, 1), "SCALAR")   # F keys x n weights
            samplers.append(pygltflib.AnimationSampler(input=t_acc, output=acc, interpolation="LINEAR"))
            channels.append(pygltflib.AnimationChannel(
                sampler=len(samplers) - 1, target=pygltflib.AnimationChannelTarget(node=int(node), path="weights")))
    gltf.animations.append(pygltflib.Animation(name=anim_name, samplers=samplers, channels=channels))
    while len(blob) % 4:
        blob.append(0)
    bufs.byteLength = len(blob)
    if Path(out_path).suffix.lower() == ".gltf":
        # One self-contained JSON file: the buffer as a data: URI (images are
        # in it already), so the output opens wherever it is copied.
        import base64
        bufs.uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode("ascii")
        data = gltf.to_json().encode("utf-8")
    else:
        bufs.uri = None
        gltf.set_binary_blob(bytes(blob))
        data = b"".join(gltf.save_to_bytes())
    with atomic_write(out_path, "wb") as f:
        f.write(data)
    return anim_name


_MAGIC_MIME = ((b"\x89PNG", "image/png"), (b"\xff\xd8", "image/jpeg"), (b"\xabKTX 20", "image/ktx2"))


def _image_mime(data: bytes, uri: str) -> str:
    for magic, mime in _MAGIC_MIME:
        if data.startswith(magic):
            return mime
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if uri.startswith("data:"):
        return uri[5:].split(";", 1)[0].split(",", 1)[0] or "application/octet-stream"
    return "image/png" if uri.lower().endswith(".png") else "image/jpeg"


def _embed_images(gltf, blob: bytearray, src_path: Path) -> None:
    """Move every image given by ``uri`` (a file beside the source, or a
    data: URI) into ``blob`` as a bufferView of buffer 0: a GLB must carry
    its images, or it opens nowhere but beside the source.  Files are read
    with the reader's checks (inside the source's folder, regular files)."""
    import pygltflib

    from .gltf_file import GltfFile
    reader = GltfFile(src_path, {}, None)
    for i, im in enumerate(gltf.images or []):
        if im.uri is None:
            continue
        data = reader.uri_bytes(im.uri, f"images[{i}]")
        while len(blob) % 4:
            blob.append(0)
        gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data)))
        blob.extend(data)
        im.mimeType = im.mimeType or _image_mime(data, im.uri)
        im.bufferView = len(gltf.bufferViews) - 1
        im.uri = None
