"""Copies of shared Khronos samples with morph targets added (no sample in
the shared data has any): the first mesh's primitives get ``T`` targets and
the first animation a ``weights`` channel on the mesh node.

Target ``k`` moves each vertex along its normal (a mesh without normals:
its direction from the mesh's centroid, and no NORMAL deltas) by ``amp * size *
sin(k + 3 * height)`` (dense, with NORMAL deltas) or, for every odd ``k``
with ``sparse=True``, only the vertices above the middle of the mesh, stored
as a sparse accessor with no bufferView (all-zero base).  The weights rise
and fall over the clip, each target with its own phase.
"""
from __future__ import annotations

import numpy as np
import pygltflib as gl


def _append(g, blob: bytearray, arr: np.ndarray, target=None) -> int:
    """Add ``arr`` as a bufferView; returns its index."""
    while len(blob) % 4:
        blob.append(0)
    off = len(blob)
    data = np.ascontiguousarray(arr).tobytes()
    blob.extend(data)
    g.bufferViews.append(gl.BufferView(buffer=0, byteOffset=off, byteLength=len(data), target=target))
    return len(g.bufferViews) - 1


def _acc(g, blob, arr, typ, with_minmax=False) -> int:
    arr = np.asarray(arr, np.float32)
    bv = _append(g, blob, arr)
    a = gl.Accessor(bufferView=bv, componentType=gl.FLOAT, count=int(arr.shape[0]), type=typ)
    if with_minmax:
        a.min = [float(x) for x in arr.min(0)]
        a.max = [float(x) for x in arr.max(0)]
    g.accessors.append(a)
    return len(g.accessors) - 1


def deltas(pos: np.ndarray, nrm: np.ndarray, T: int, amp: float = 0.08, sparse: bool = True):
    """``[(position deltas (V, 3), normal deltas (V, 3) | None, sparse rows | None)]`` per target."""
    size = float((pos.max(0) - pos.min(0)).max())
    lo, hi = pos.min(0), pos.max(0)
    axis = int(np.argmax(hi - lo))
    h = (pos[:, axis] - lo[axis]) / max(hi[axis] - lo[axis], 1e-12)
    out = []
    for k in range(T):
        d = amp * size * np.sin(k + 3.0 * h)[:, None] * nrm
        if sparse and k % 2 == 1:
            rows = np.nonzero(h > 0.5)[0]
            d2 = np.zeros_like(d)
            d2[rows] = d[rows]
            out.append((d2, None, rows))
        else:
            dn = 0.3 * np.cos(k + 3.0 * h)[:, None] * np.roll(nrm, 1, axis=1)
            out.append((d, dn, None))
    return out


def morph_copy(src, out, T: int = 2, sparse: bool = True, animate: bool = True, names: bool = True,
               anim: int = 0, prefix: str = "shape"):
    """Write ``out`` (.glb): ``src`` with ``T`` morph targets on mesh 0
    (named ``<prefix><k>``), animation ``anim`` animating their weights.
    Returns the per-target ``deltas`` (raw mesh space) of primitive 0."""
    g = gl.GLTF2.load(str(src))
    blob = bytearray(g.binary_blob())
    first = None
    for prim in g.meshes[0].primitives:
        pa = g.accessors[prim.attributes.POSITION]
        pos = _read(g, blob, prim.attributes.POSITION, 3)
        if prim.attributes.NORMAL is not None:
            nrm = _read(g, blob, prim.attributes.NORMAL, 3)
        else:   # a flat-shaded mesh (Fox): deltas along the radial direction, no NORMAL deltas
            r = pos - pos.mean(0)
            nrm = r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-12)
        ds = deltas(pos, nrm, T, sparse=sparse)
        if prim.attributes.NORMAL is None:
            ds = [(d, None, rows) for d, _, rows in ds]
        first = first or ds
        targets = []
        for d, dn, rows in ds:
            t = {}
            if rows is None:
                t["POSITION"] = _acc(g, blob, d, "VEC3", True)
            else:
                ib = _append(g, blob, rows.astype(np.uint32))
                vb = _append(g, blob, d[rows].astype(np.float32))
                a = gl.Accessor(componentType=gl.FLOAT, count=pa.count, type="VEC3",
                                min=[float(x) for x in d.min(0)], max=[float(x) for x in d.max(0)],
                                sparse=gl.Sparse(count=int(rows.size),
                                                 indices=gl.AccessorSparseIndices(bufferView=ib, componentType=gl.UNSIGNED_INT),
                                                 values=gl.AccessorSparseValues(bufferView=vb)))
                g.accessors.append(a)
                t["POSITION"] = len(g.accessors) - 1
            if dn is not None:
                t["NORMAL"] = _acc(g, blob, dn, "VEC3")
            targets.append(t)
        prim.targets = targets
    g.meshes[0].weights = [0.25] + [0.0] * (T - 1)
    if names:
        g.meshes[0].extras = {"targetNames": [f"{prefix}{k}" for k in range(T)]}
    if animate and g.animations:
        an = g.animations[anim]
        tin = an.samplers[an.channels[0].sampler].input
        times = _read(g, blob, tin, 1)[:, 0]
        K = times.size
        ph = np.arange(T)[None, :]
        w = 0.5 + 0.5 * np.sin(2 * np.pi * (times[:, None] - times[0]) / max(times[-1] - times[0], 1e-9) + ph)
        wa = _acc(g, blob, w.reshape(-1, 1), "SCALAR")
        an.samplers.append(gl.AnimationSampler(input=tin, output=wa, interpolation="LINEAR"))
        node = next(i for i, n in enumerate(g.nodes) if n.mesh == 0)
        an.channels.append(gl.AnimationChannel(sampler=len(an.samplers) - 1,
                                               target=gl.AnimationChannelTarget(node=node, path="weights")))
        assert K > 1
    g.buffers[0].byteLength = len(blob)
    g.set_binary_blob(bytes(blob))
    g.save_binary(str(out))
    return first


def _read(g, blob, ai, n) -> np.ndarray:
    a = g.accessors[ai]
    assert a.componentType == gl.FLOAT and a.sparse is None
    bv = g.bufferViews[a.bufferView]
    off = (bv.byteOffset or 0) + (a.byteOffset or 0)
    stride = bv.byteStride or 4 * n
    buf = np.frombuffer(bytes(blob), np.uint8)[off:]
    rows = np.lib.stride_tricks.as_strided(buf, (a.count, 4 * n), (stride, 1))
    return rows.copy().view(np.float32).astype(np.float64)


def unskinned_copy(src, out):
    """Write ``out`` (.glb): ``src`` with its skins taken away (no ``skin`` on
    any node, no JOINTS/WEIGHTS attributes): its meshes become static meshes
    of their nodes, its animations stay node animations."""
    g = gl.GLTF2.load(str(src))
    for nd in g.nodes:
        nd.skin = None
    g.skins = []
    for m in g.meshes:
        for prim in m.primitives:
            prim.attributes.JOINTS_0 = None
            prim.attributes.WEIGHTS_0 = None
    g.save_binary(str(out))
