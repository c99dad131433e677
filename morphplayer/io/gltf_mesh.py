"""Mesh primitives of a glTF file -> :class:`SkinnedMesh` / :class:`StaticMesh` (internal).

See :mod:`morphplayer.io.gltf` for the conventions (concatenated primitives,
the bind matrix ``B`` baked into the vertices, the re-expressed inverse bind
matrices).
"""
from __future__ import annotations

import warnings

import numpy as np

from ..core.skinning import MeshPart, SkinnedMesh
from .gltf_draco import draco_primitive
from .gltf_file import GltfWarning, num_list
from .gltf_morph import build_morph, read_targets

# ------------------------------------------------------------------ meshes
def _tri_indices(doc, prim, V, where, decoded=None):
    mode = prim.get("mode", 4)
    if decoded is not None:
        if mode not in (4, 5, 6):
            doc.fail(f"{where}: a Draco-compressed primitive must be triangles (mode {mode!r})")
        return decoded   # Draco gives triangles whatever the mode
    if "indices" in prim:
        idx = doc.accessor(prim["indices"], where + " indices", ("SCALAR",), integer=True)[:, 0]
        if idx.size and (idx.min() < 0 or idx.max() >= V):
            doc.fail(f"{where}: vertex index {int(idx.max())} out of range ({V} vertices)")
    else:
        idx = np.arange(V, dtype=np.int64)
    if mode == 4:
        if idx.size % 3:
            doc.fail(f"{where}: {idx.size} triangle indices is not a multiple of 3")
        return idx.reshape(-1, 3)
    if mode == 5:  # strip: flip every other triangle to keep the winding
        n = idx.size - 2
        if n <= 0:
            return np.zeros((0, 3), np.int64)
        k = np.arange(n)
        a, b, c = idx[k], idx[k + 1], idx[k + 2]
        odd = (k % 2) == 1
        return np.stack([a, np.where(odd, c, b), np.where(odd, b, c)], axis=1)
    if mode == 6:  # fan
        n = idx.size - 2
        if n <= 0:
            return np.zeros((0, 3), np.int64)
        k = np.arange(n)
        return np.stack([np.full(n, idx[0]), idx[k + 1], idx[k + 2]], axis=1)
    if mode in (0, 1, 2, 3):
        return None  # points/lines: nothing to shade
    doc.fail(f"{where}: primitive mode {mode!r} invalid")


def read_primitive(doc, mi, pi, prim, want_skin):
    where = f"meshes[{mi}].primitives[{pi}]"
    attrs = prim.get("attributes")
    if not isinstance(attrs, dict) or "POSITION" not in attrs:
        doc.fail(f"{where} has no POSITION attribute")
    draco = draco_primitive(doc, prim, where)
    dec = draco[0] if draco is not None else {}

    def fetch(name, types, integer, finite):
        if name not in dec:
            return doc.accessor(attrs[name], f"{where} {name}", types, integer, finite)
        a = dec[name]
        if integer and a.dtype.kind == "f":
            doc.fail(f"{where} {name}: integer data required, the Draco attribute holds floats")
        if finite and not integer and not np.all(np.isfinite(a)):
            doc.fail(f"{where} {name}: Draco data holds NaN or infinity")
        if a.shape[1] != int(types[0][-1]):
            doc.fail(f"{where} {name}: Draco attribute has {a.shape[1]} components where {types[0]} is required")
        return a.astype(np.int64) if integer else a.astype(np.float64)

    pos = fetch("POSITION", ("VEC3",), False, True)
    V = pos.shape[0]
    tris = _tri_indices(doc, prim, V, where, None if draco is None else draco[1])
    if tris is None:
        return None

    def attr(name, types, integer=False, finite=True):
        if name not in attrs:
            return None
        a = fetch(name, types, integer, finite)
        if a.shape[0] != V:
            doc.fail(f"{where}: {name} has {a.shape[0]} elements for {V} vertices")
        return a

    out = {"positions": pos, "triangles": tris, "normals": attr("NORMAL", ("VEC3",)),
           "material": prim.get("material"), "targets": read_targets(doc, prim, where, V)}
    mat = _material(doc, prim.get("material"), where)
    out["base_color"], out["texture_ref"], out["texcoord"] = mat
    out["uvs"] = attr(f"TEXCOORD_{out['texcoord']}", ("VEC2",))
    if want_skin:
        js, ws = [], []
        n = 0
        while f"JOINTS_{n}" in attrs or f"WEIGHTS_{n}" in attrs:
            j = attr(f"JOINTS_{n}", ("VEC4",), integer=True)
            w = attr(f"WEIGHTS_{n}", ("VEC4",), finite=False)  # NaN/inf repaired later
            if j is None or w is None:
                doc.fail(f"{where}: JOINTS_{n} and WEIGHTS_{n} must come together")
            js.append(j)
            ws.append(w)
            n += 1
        out["joints"] = np.concatenate(js, axis=1) if js else None
        out["weights"] = np.concatenate(ws, axis=1) if ws else None
    return out


def _material(doc, mi, where):
    """``(base_color (4,), texture index or None, texcoord set)``."""
    if mi is None:
        return np.ones(4), None, 0
    m = doc.item("materials", mi, where)
    pbr = m.get("pbrMetallicRoughness", {}) or {}
    bc = pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])
    bc = num_list(doc, bc, 4, f"materials[{mi}].baseColorFactor")
    tex = pbr.get("baseColorTexture")
    if isinstance(tex, dict) and "index" in tex:
        tc = tex.get("texCoord", 0)
        return bc, tex["index"], tc if isinstance(tc, int) and tc >= 0 else 0
    return bc, None, 0


def _texture(doc, ti, where):
    t = doc.item("textures", ti, where)
    src = t.get("source")
    if src is None:
        return None  # only an extension's image (basisu/webp); no base colour image
    return doc.image(src, f"textures[{ti}]")


def _vertex_normals(pos, tris):
    n = np.zeros_like(pos)
    fn = np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]])
    for c in range(3):
        np.add.at(n, tris[:, c], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(ln > 0, ln, 1.0)


def _concat(prims, key, V_each, width, fill):
    parts = [p[key] if p[key] is not None else np.full((v, width), fill) for p, v in zip(prims, V_each)]
    return np.concatenate(parts, axis=0)


def merge_primitives(doc, prims, with_skin):
    V_each = [p["positions"].shape[0] for p in prims]
    starts = np.cumsum([0] + V_each[:-1])
    pos = np.concatenate([p["positions"] for p in prims])
    tris = np.concatenate([p["triangles"] + s for p, s in zip(prims, starts)])
    has_n = [p["normals"] is not None for p in prims]
    if all(has_n):
        nrm = np.concatenate([p["normals"] for p in prims])
    elif any(has_n):
        nrm = np.concatenate([p["normals"] if p["normals"] is not None
                              else _vertex_normals(p["positions"], p["triangles"]) for p in prims])
    else:
        nrm = None
    uvs = _concat(prims, "uvs", V_each, 2, 0.0) if any(p["uvs"] is not None for p in prims) else None
    # Runs of triangles sharing a material, in order: (first, count, primitive of the run).
    runs, first = [], 0
    for p in prims:
        n = p["triangles"].shape[0]
        if runs and runs[-1][2]["material"] == p["material"]:
            runs[-1][1] += n
        else:
            runs.append([first, n, p])
        first += n
    out = {"positions": pos, "triangles": tris, "normals": nrm, "uvs": uvs, "runs": runs,
           "base_color": prims[0]["base_color"], "texture_ref": prims[0]["texture_ref"]}
    if with_skin:
        K = max((p["joints"].shape[1] for p in prims if p["joints"] is not None), default=4)
        js, ws = [], []
        for p, v in zip(prims, V_each):
            j = np.zeros((v, K), np.int64)
            w = np.zeros((v, K))
            if p["joints"] is not None:
                j[:, :p["joints"].shape[1]] = p["joints"]
                w[:, :p["weights"].shape[1]] = p["weights"]
            js.append(j)
            ws.append(w)
        out["joints"], out["weights"] = np.concatenate(js), np.concatenate(ws)
    return out


def repair_weights(jt, wt, root_slot: int, nj: int | None = None):
    """Make skin weights usable the way Blender and three.js read them.

    jt ``(V, K)`` skin-joint slots (valid wherever the weight is positive;
    with ``nj``, slots outside ``0..nj-1`` are never chosen); wt ``(V, K)``
    raw weights that may hold NaN, +-inf, negatives, or rows whose sum is
    far from 1.  Non-finite and negative weights become 0 and
    each row is renormalised to sum 1.  A row with no finite positive weight
    left is bound wholly (weight 1) to its strongest influence -- a ``+inf``
    weight first (what its author meant), else the largest finite ``|w|`` --
    or to ``root_slot`` when it has none (all zero or NaN).

    Returns ``(jt, wt, repaired, bound)``: jt ``(V, K)`` with the slot of
    every zero weight set to the row's first weighted slot (so no junk index
    survives), wt ``(V, K)`` rows summing to 1, the number of rows that were
    broken (a non-finite or negative weight, or no weight at all) and how
    many of them were bound to one joint.  Rows that merely do not sum to 1
    are renormalised without being counted: Khronos' own CesiumMan has sums
    down to 0.18, and every viewer renormalises them.
    """
    wt = np.asarray(wt, np.float64)
    jt = np.asarray(jt, np.int64).copy()
    finite = np.isfinite(wt)
    w = np.where(finite & (wt > 0), wt, 0.0)
    tot = w.sum(axis=1)
    none = ~(tot > 0)
    repaired = ~finite.all(axis=1) | (wt < 0).any(axis=1) | none
    if np.any(none):
        rows = np.nonzero(none)[0]
        sub = wt[rows]
        score = np.where(np.isfinite(sub), np.abs(sub), -1.0)
        score[sub == np.inf] = np.inf
        score[sub == 0] = -1.0
        if nj is not None:
            js = jt[rows]
            score[(js < 0) | (js >= nj)] = -1.0
        k = np.argmax(score, axis=1)
        has = score[np.arange(rows.size), k] > 0
        w[rows] = 0.0
        w[rows, k] = 1.0
        jt[rows[~has], k[~has]] = root_slot
        tot[rows] = 1.0
    w /= tot[:, None]
    first = np.argmax(w > 0, axis=1)
    jt = np.where(w > 0, jt, jt[np.arange(jt.shape[0]), first][:, None])
    return jt, w, int(repaired.sum()), int(none.sum())


def _root_slot(skin, rig, kj) -> int:
    """Skin slot of the skin's root joint: ``skin.skeleton`` where it is one of
    the skin's joints, else the joint nearest the skeleton's root."""
    sk = skin.get("skeleton")
    joints = skin["joints"]
    if isinstance(sk, int) and sk in joints:
        return joints.index(sk)
    return int(np.argmin(kj))


def transform_normals(m, n):
    a = m[:3, :3]
    c = np.stack([np.cross(a[:, 1], a[:, 2]), np.cross(a[:, 2], a[:, 0]), np.cross(a[:, 0], a[:, 1])], axis=1)
    out = n @ c.T
    ln = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(ln > 0, ln, 1.0)


def _skin_bind(doc, rig, skin, skin_i, mesh_node, nodes, G):
    """``(kj, GI, B)`` of one skin: its joints' skeleton indices, glTF's rest
    skinning matrices ``G_j @ IBM_j`` and the bind matrix ``B`` baked into
    its vertices (see the module doc of :mod:`.gltf`)."""
    where = f"skins[{skin_i}]"
    joints = skin["joints"]
    nj = len(joints)
    if "inverseBindMatrices" in skin:
        ib = doc.accessor(skin["inverseBindMatrices"], where + " inverseBindMatrices", ("MAT4",))
        if ib.shape[0] < nj:
            doc.fail(f"{where}: {ib.shape[0]} inverse bind matrices for {nj} joints")
        # glTF stores column-major: reading rows gives the transpose.
        ib = ib[:nj].reshape(nj, 4, 4).transpose(0, 2, 1)
    else:
        ib = np.broadcast_to(np.eye(4), (nj, 4, 4)).copy()
    kj = np.array([rig.jindex[j] for j in joints], np.int64)
    GI = G[kj] @ ib  # glTF's rest skinning matrices
    ref = GI[0]
    if np.abs(GI - ref).max() <= 1e-4 * _mat_scale(ref):
        B = ref.copy()
    else:
        B = nodes.world(mesh_node)
    if abs(np.linalg.det(B[:3, :3])) < 1e-12:
        doc.fail(f"{where}: the bind transform is singular")
    return kj, GI, B


def _mat_scale(m) -> float:
    return max(float(np.abs(m[..., :3, 3]).max()), float(np.abs(m[..., :3, :3]).max()), 1e-12)


def rigid_groups(rig, rigid) -> dict:
    """:func:`build_skinned_mesh` groups that play unskinned meshes with
    morph targets (issue 15): for a file with no skinned mesh, each mesh
    node ``(node, primitives)`` in ``rigid`` that is a joint of the rig
    becomes a one-joint skin of itself without inverse bind matrices -- by
    glTF's skinning formula exactly the node's own world transform, the rule
    for an unskinned mesh -- so its targets blend in the vertex shader like a
    skinned mesh's and the node's animation moves it.  Only where some
    primitive has targets: files of plain props keep drawing as before (their
    skeleton).  ``{}`` when there is nothing to play."""
    if not any(p["targets"] is not None for _, prims in rigid for p in prims):
        return {}
    return {f"(mesh node {n})": (f"(mesh node {n})", {"joints": [n]},
                                 [dict(p, joints=None, weights=None) for p in prims], n)
            for n, prims in rigid if n in rig.jindex}


def build_skinned_mesh(doc, rig, skel, groups, nodes, F, Finv, G):
    """One :class:`SkinnedMesh` of every group ``(skin_i, skin, prims,
    mesh_node)``: the skins of one character (a VRM avatar has one per body
    part, over shared bones).  Each skin's vertices are baked with its own
    ``B``; the inverse bind of a joint must then agree between the skins that
    share it (they were bound in one pose), else the later skin's meshes are
    left out with a warning.  Returns ``(mesh, B of the first skin)``."""
    inv_bind = Finv.copy()  # non-skin joints: F @ inverse_bind = I at rest
    have = np.zeros(len(Finv), bool)
    baked, used_prims, B_first, first_node, B_of = [], [], None, None, []
    n_fixed = n_bound = 0
    for skin_i, skin, prims, mesh_node in groups:
        where = f"skins[{skin_i}]"
        kj, GI, B = _skin_bind(doc, rig, skin, skin_i, mesh_node, nodes, G)
        cand = Finv[kj] @ GI @ np.linalg.inv(B)
        shared = have[kj]
        if np.any(shared) and np.abs(cand[shared] - inv_bind[kj[shared]]).max() > 1e-4 * _mat_scale(cand):
            warnings.warn(f"{doc.path}: mesh node {mesh_node} uses {where}, bound in another pose than "
                          f"the skin loaded first; it is left out", GltfWarning, stacklevel=4)
            continue
        inv_bind[kj] = cand
        have[kj] = True
        if B_first is None:
            B_first, first_node = B, mesh_node
        nj = len(kj)
        root = _root_slot(skin, rig, kj)
        for p in prims:
            if p["joints"] is None:   # a primitive of a skinned mesh without skin attributes
                jt = np.full((p["positions"].shape[0], 1), root, np.int64)
                wt = np.ones((p["positions"].shape[0], 1))
            else:
                jt, wt = p["joints"], p["weights"]
                # Exporters leave junk indices on zero-weight influences: only
                # weighted ones must name a skin joint (NaN and negative weights
                # are zeroed below, so their indices do not matter either).
                bad = (wt > 0) & ((jt < 0) | (jt >= nj))
                if np.any(bad):
                    doc.fail(f"{where}: JOINTS_0 holds joint {int(jt[bad].max())} but the skin has {nj} joints")
                jt, wt, nf, nb = repair_weights(jt, wt, root, nj)
                n_fixed, n_bound = n_fixed + nf, n_bound + nb
            q = dict(p)
            q["positions"] = p["positions"] @ B[:3, :3].T + B[:3, 3]
            q["normals"] = None if p["normals"] is None else transform_normals(B, p["normals"])
            q["joints"], q["weights"] = kj[jt], wt
            baked.append(q)
            used_prims.append(p)
            B_of.append(B)
    if not baked:
        return None, None
    if n_fixed:
        warnings.warn(f"{doc.path}: skin weights of {n_fixed} vertices repaired (NaN, infinite or "
                      f"negative weights zeroed, sums renormalised; {n_bound} with no weight left "
                      "bound wholly to one joint)", GltfWarning, stacklevel=4)
    merged = merge_primitives(doc, baked, True)
    pos, nrm = merged["positions"], merged["normals"]
    # merge_primitives pads narrower influence sets with (joint 0, weight 0).
    jt, wt = merged["joints"], merged["weights"]
    B, mesh_node, prims = B_first, first_node, used_prims
    textures = {}   # texture index -> image, each read once

    def texture_of(ref):
        if ref is None:
            return None
        if ref not in textures:
            textures[ref] = _texture(doc, ref, "material")
        return textures[ref]
    tex = texture_of(merged["texture_ref"])
    parts = ()
    if len(merged["runs"]) > 1:  # several materials (equal neighbours are one run already)
        parts = tuple(MeshPart(int(f), int(n), np.asarray(p["base_color"], np.float64), texture_of(p["texture_ref"]),
                               _double_sided(doc, [p]))
                      for f, n, p in merged["runs"])
    name = doc.js["nodes"][mesh_node].get("name") or f"mesh{doc.js['nodes'][mesh_node]['mesh']}"
    mesh = SkinnedMesh(skel, pos.astype(np.float32), merged["triangles"].astype(np.int32),
                       jt.astype(np.int32), wt.astype(np.float32), inv_bind,
                       None if nrm is None else nrm.astype(np.float32),
                       None if merged["uvs"] is None else merged["uvs"].astype(np.float32),
                       np.asarray(merged["base_color"], np.float64), tex, str(name))
    mesh.double_sided = _double_sided(doc, prims)
    mesh.parts = parts
    mesh.morph = build_morph(doc, baked, B_of)   # deltas in the baked (B) space, as the vertices
    return mesh, B


def _double_sided(doc, prims) -> bool:
    """True if any primitive's material is ``doubleSided`` (the renderer then
    draws back faces instead of culling them)."""
    mats = doc.js.get("materials") or []
    for p in prims:
        mi = p.get("material")
        if isinstance(mi, int) and 0 <= mi < len(mats) and isinstance(mats[mi], dict):
            if mats[mi].get("doubleSided") is True:
                return True
    return False
