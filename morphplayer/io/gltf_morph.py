"""glTF morph targets and ``weights`` animation channels (internal to
:mod:`morphplayer.io.gltf`).

- :func:`read_targets`: one primitive's ``targets`` -> position / normal
  deltas ``(T, V, 3)`` (sparse accessors included: :class:`.gltf_file.GltfFile`
  applies them; a target without ``POSITION`` has zero position deltas).
- :func:`build_morph`: the baked primitives of the skinned mesh ->
  :class:`~morphplayer.core.morph_targets.MorphTargets` (one slot range per
  mesh node, deltas in the baked bind space).
- :func:`weight_sampler`: a ``weights`` channel's sampler -> key times and
  values ``(K, T)`` / ``(K, 3, T)`` (CUBICSPLINE), sampled like any channel.
"""
from __future__ import annotations

import numpy as np

from ..core.morph_targets import MorphTargets
from .gltf_file import num_list

# Float32 deltas over all targets x vertices of a character: 64M floats
# (256 MB).  More is no character a realtime viewer can hold.
_MAX_DELTAS = 64 * 1024 * 1024


def target_count(doc, node: int) -> int:
    """Number of morph targets of node ``node``'s mesh (0: none)."""
    nd = doc.js["nodes"][node]
    mi = nd.get("mesh")
    if not isinstance(mi, int) or isinstance(mi, bool):
        return 0
    m = doc.item("meshes", mi, f"nodes[{node}]")
    prs = m.get("primitives")
    if not isinstance(prs, list) or not prs or not isinstance(prs[0], dict):
        return 0
    t = prs[0].get("targets")
    return len(t) if isinstance(t, list) else 0


def read_targets(doc, prim, where: str, V: int):
    """``(positions (T, V, 3), normals (T, V, 3) | None)`` float64 deltas of
    a primitive, or None without targets."""
    tg = prim.get("targets")
    if tg is None:
        return None
    if not isinstance(tg, list) or not all(isinstance(t, dict) for t in tg):
        doc.fail(f"{where}: targets is not an array of objects")
    if not tg:
        return None
    if len(tg) * V * 2 > _MAX_DELTAS:
        doc.fail(f"{where}: {len(tg)} morph targets x {V} vertices is more than the {_MAX_DELTAS // 2} "
                 "deltas this tool holds")
    pos = np.zeros((len(tg), V, 3))
    has_n = any("NORMAL" in t for t in tg)
    nrm = np.zeros((len(tg), V, 3)) if has_n else None
    for k, t in enumerate(tg):
        for name, dst in (("POSITION", pos), ("NORMAL", nrm)):
            if name not in t:
                continue
            a = doc.accessor(t[name], f"{where} targets[{k}] {name}", ("VEC3",))
            if a.shape[0] != V:
                doc.fail(f"{where}: targets[{k}] {name} has {a.shape[0]} elements for {V} vertices")
            dst[k] = a
    return pos, nrm


def default_weights(doc, node: int, T: int) -> np.ndarray:
    """``(T,)`` weights shown without animation: the node's ``weights``,
    else its mesh's, else zeros (glTF 2.0, "Morph Targets")."""
    nd = doc.js["nodes"][node]
    m = doc.js["meshes"][nd["mesh"]]
    for owner, where in ((nd, f"nodes[{node}].weights"), (m, f"meshes[{nd['mesh']}].weights")):
        if "weights" in owner:
            return num_list(doc, owner["weights"], T, where)
    return np.zeros(T)


def _names(doc, node: int, T: int) -> list:
    m = doc.js["meshes"][doc.js["nodes"][node]["mesh"]]
    ex = m.get("extras") if isinstance(m.get("extras"), dict) else {}
    names = ex.get("targetNames")
    if isinstance(names, list) and len(names) == T and all(isinstance(s, str) for s in names):
        return list(names)
    return [f"{node}:{k}" for k in range(T)]


def build_morph(doc, baked: list, B_of: list) -> MorphTargets | None:
    """MorphTargets of the merged skinned mesh.

    baked: the primitives in merge order, each a dict with ``positions``
    ``(V_i, 3)``, ``targets`` (from :func:`read_targets`, raw mesh space, or
    None) and ``morph_node`` (its glTF node); B_of: each primitive's baked
    bind matrix ``(4, 4)``.  Primitives of one node share its slots (glTF asks
    all primitives of a mesh to have the same targets); a primitive without
    targets in a node with some has zero deltas.  None when no primitive has
    targets.
    """
    slots, order = {}, []
    for p in baked:
        n = p["morph_node"]
        if n in slots:
            continue
        T = target_count(doc, n)
        if T:
            slots[n] = (sum(c for _, c in slots.values()), T)
            order.append(n)
    if not slots:
        return None
    T = sum(c for _, c in slots.values())
    V_each = [p["positions"].shape[0] for p in baked]
    V = sum(V_each)
    if T * V * 2 > _MAX_DELTAS:
        doc.fail(f"{T} morph targets x {V} vertices is more than the {_MAX_DELTAS // 2} deltas this tool holds")
    pos = np.zeros((T, V, 3), np.float32)
    has_n = any(p["targets"] is not None and p["targets"][1] is not None for p in baked)
    nrm = np.zeros((T, V, 3), np.float32) if has_n else None
    start = 0
    for p, v, B in zip(baked, V_each, B_of):
        tg = p["targets"]
        if tg is not None and p["morph_node"] in slots:
            first, n = slots[p["morph_node"]]
            if tg[0].shape[0] != n:
                doc.fail(f"mesh node {p['morph_node']}: a primitive has {tg[0].shape[0]} morph targets, "
                         f"another {n} (glTF asks for the same number)")
            L = B[:3, :3]
            pos[first:first + n, start:start + v] = tg[0] @ L.T
            if tg[1] is not None:
                # Deltas of normals go through the normal matrix (cofactor),
                # scaled so a rigid B keeps their length like the base normals.
                C = np.stack([np.cross(L[:, 1], L[:, 2]), np.cross(L[:, 2], L[:, 0]),
                              np.cross(L[:, 0], L[:, 1])], axis=1)
                s2 = abs(np.linalg.det(L)) ** (2.0 / 3.0)
                nrm[first:first + n, start:start + v] = tg[1] @ (C / s2).T
        start += v
    default = np.concatenate([default_weights(doc, n, slots[n][1]) for n in order])
    names = tuple(s for n in order for s in _names(doc, n, slots[n][1]))
    return MorphTargets(pos, nrm, default, names, slots)


def weight_sampler(doc, where: str, smp: dict, T: int):
    """``(times (K,), values (K, T) or (K, 3, T), interpolation)`` of a
    ``weights`` channel's sampler for a mesh with ``T`` targets."""
    interp = smp.get("interpolation", "LINEAR")
    if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
        doc.fail(f"{where}: interpolation {interp!r} unknown")
    times = doc.accessor(smp.get("input"), where + " input", ("SCALAR",))[:, 0]
    if np.any(np.diff(times) < 0):
        doc.fail(f"{where}: key times decrease")
    vals = doc.accessor(smp.get("output"), where + " output", ("SCALAR",))[:, 0]
    K = times.shape[0]
    mult = 3 if interp == "CUBICSPLINE" else 1
    if K == 0 or vals.shape[0] != K * mult * T:
        doc.fail(f"{where}: {vals.shape[0]} weights for {K} key times x {T} morph targets"
                 + (" (CUBICSPLINE needs 3 per key)" if mult == 3 else ""))
    vals = vals.reshape(K, 3, T) if mult == 3 else vals.reshape(K, T)
    return times, vals, interp
