"""glTF 2.0 / GLB reader: skins -> Skeleton, animations -> Motion, skinned mesh.

``read_gltf(path, fps=30.0) -> GltfAsset``.  The choices made here, all of
which the tests check:

Skeleton
    The joints of one skin (the skin of the first skinned mesh node met in the
    default scene, else ``skins[0]``) and of the scene's other skins that
    share a joint with it (one character's body parts, as VRM avatars have
    them; a skin sharing none is another character, left out); a file
    without skins uses the nodes of
    its VRM ``humanBones`` map -- a ``.vrma`` VRM Animation -- or else every
    node of the scene), plus the fewest ancestor nodes that join them into one tree
    (the nodes on the paths from each joint up to their lowest common
    ancestor; joints under different top-level nodes get a synthetic root
    ``"__root__"``).  Depth-first pre-order following the nodes' ``children``
    order, so ``parents[j] < j``.  ``GltfAsset.joint_nodes[j]`` is the glTF
    node of joint ``j`` (-1 for a synthetic root).

    Rest pose = the nodes' TRS at load: ``rest_rot`` the node rotations,
    ``offsets`` the node translations.  The transforms of non-joint ancestors
    of the skeleton root (CesiumMan's Z-up-to-Y-up node, Blender's Armature)
    are *folded into the root*: its rest rotation becomes ``Q_anc * r`` and its
    offset ``G_anc @ t``, so the skeleton's space is the glTF scene's world
    space (Y up) and FK of the rest pose reproduces the glTF world matrices of
    the joint nodes.  Animated ancestors are folded the same way per frame.

    Scale: skeletons here are rigid.  A uniform scale (of an ancestor or of a
    joint) is baked into the offsets of everything below it, which is exact;
    a non-uniform one is approximated by its geometric mean (with a
    :class:`GltfWarning`).  The inverse bind matrices are re-expressed so that
    skinning with our FK reproduces glTF's skinning exactly at the rest pose
    whatever the scales.  Animated ``scale`` channels of joints become the
    motion's ``local_scale`` (relative to the rest scale; None when no joint
    scales), which FK and skinning apply exactly, so skinning matches glTF's
    at every frame when the rest scales are uniform; an animated scale of
    the nodes above the skeleton scales the folded joints' frames by its
    ratio to the rest (uniform; a non-uniform one by its geometric mean,
    with a warning).

Animations
    Every glTF animation, resampled at about ``fps``: ``round(t_last * fps)
    + 1`` frames spread evenly over ``[0, t_last]`` (as
    :meth:`Motion.resampled` does), so the last frame is the last key and a
    looping clip stays seamless; the Motion's rate is that spacing (Fox's
    0.7083 s Walk: 22 frames at 29.65 fps; at exactly 30 fps it ended 0.008 s
    short of its last key and popped at every loop).  Times are absolute (a
    clip whose first key is at 0.04 s holds its first key before it).  LINEAR (slerp for rotations),
    STEP and CUBICSPLINE (Hermite, tangents times the key interval, rotations
    normalised).  Channels on nodes outside the skeleton and its ancestors,
    and ``weights`` channels, are ignored.  Joints not animated keep their rest
    TRS.  ``root_pos`` is the root's (folded) translation; when a non-root
    joint's animated translation departs from its rest offset (by more than
    1e-5 of the skeleton's size) the motion carries ``local_pos``.  Unnamed
    animations are ``"animation<i>"``; repeated names get ``"_<i>"``.

Skinned mesh
    All primitives of every mesh node using those skins, concatenated
    (material: the first primitive's).  ``JOINTS_n``/``WEIGHTS_n`` sets are
    joined (K = 4 per set), joint indices mapped to skeleton joints, weights
    repaired and normalised (:func:`.gltf_mesh.repair_weights`: NaN, inf and
    negative weights are zeroed, one warning counts the vertices; a vertex
    with no weight left is bound to its strongest influence or the skin's
    root joint).  Draco-compressed primitives are decoded
    (:mod:`.gltf_draco`).
    glTF ignores a skinned mesh node's own transform and skins mesh-space
    vertices with ``G_j @ IBM_j``.  We bake one matrix ``B`` into the
    vertices -- the common value of ``G_j @ IBM_j`` at rest when all joints
    agree (the usual case: rest pose = bind pose), else the mesh node's world
    matrix -- and store ``inverse_bind[j] = inv(F_j) @ G_j @ IBM_j @ inv(B)``
    (``F_j`` our FK rest matrix); each skin bakes its own ``B``, and skins
    sharing a joint must agree on its ``inverse_bind`` (else the later one's
    meshes are left out, with a warning).  Then skinning with our FK gives exactly
    glTF's result at any pose we can represent, and ``F_j @ inverse_bind[j] =
    I`` at rest whenever the file's rest pose is its bind pose.  Missing
    normals stay None (glTF asks for flat shading, which the renderer does
    from screen-space derivatives) unless only some primitives lack them.
    ``GltfAsset.bind_matrix`` records ``B``.

Names
    Unnamed joint nodes are ``"joint_<node index>"``; a name used twice keeps
    its first use and later ones become ``"<name>_<node index>"``.

Safety
    Buffer and image URIs are ``data:`` URIs or paths that must resolve inside
    the file's folder (:func:`morphplayer.errors.safe_child_path`).  Every
    index, offset and length is checked; bad input raises
    :class:`~morphplayer.errors.InputError` naming the file (and the JSON line
    for a ``.gltf`` that is not JSON).

Layout: this module (nodes, skeleton, animations, assembly),
:mod:`.gltf_file` (GLB/JSON container, buffers, accessors, images) and
:mod:`.gltf_mesh` (primitives, materials, the skinned mesh).

The JSON is read with the standard ``json`` module rather than pygltflib's
dataclass model: pygltflib takes ~50 ms to build its objects for Fox.glb's
16 KB of JSON, more than all the rest of the load together (pygltflib is
still what the tests use to *write* small glTF files).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.fk import fk, world_matrices
from ..core.motion import Motion, MotionError, fit_rate, resample_count
from ..core.skeleton import Skeleton, SkeletonError
from ..core.quat import mat3_to_quat, qmul, qnormalize, qslerp
from ..core.transforms import compose_trs
from ..errors import InputError
from ..core.skinning import SkinnedMesh
from .gltf_file import GltfFile, GltfWarning, num_list, open_gltf
from .gltf_mesh import build_skinned_mesh, merge_primitives, read_primitive, transform_normals
from .mesh import StaticMesh

_MAX_NODES = 1_000_000  # more is not a real asset; the per-node loop stays ~seconds
_MAX_FRAMES = 1_000_000  # 9 hours at 30 fps: a longer clip is a broken time accessor

__all__ = ["read_gltf", "GltfAsset", "GltfWarning"]


@dataclass(eq=False)
class GltfAsset:
    """What :func:`read_gltf` returns (see the module docstring for semantics).

    - ``skeleton``: the skin's joints (+ joining ancestors), world space;
    - ``animations``: name -> :class:`Motion` at the requested fps, file order;
    - ``mesh``: the skinned mesh or None;
    - ``static_meshes``: meshes of nodes without a skin, in world space at rest;
    - ``joint_nodes (J,)``: glTF node index of each joint (-1: synthetic root);
    - ``bind_matrix (4, 4)``: the matrix baked into the mesh's positions.
    """
    path: Path
    skeleton: Skeleton
    animations: dict = field(default_factory=dict)
    mesh: SkinnedMesh | None = None
    static_meshes: list = field(default_factory=list)
    joint_nodes: np.ndarray = None
    bind_matrix: np.ndarray = None


# ------------------------------------------------------------------- nodes
class _Nodes:
    """Node hierarchy and rest TRS of every node (arrays indexed by node)."""

    def __init__(self, doc: GltfFile):
        nodes = doc.array("nodes")
        N = len(nodes)
        if N > _MAX_NODES:
            doc.fail(f"{N} nodes; more than {_MAX_NODES} is not a real asset")
        self.N = N
        self.parent = np.full(N, -1, np.int64)
        self.children: list = []
        self.t = np.zeros((N, 3))
        self.r = np.zeros((N, 4))
        self.r[:, 0] = 1.0
        self.s = np.ones((N, 3))
        self.raw_names = []
        for i, nd in enumerate(nodes):
            if not isinstance(nd, dict):
                doc.fail(f"nodes[{i}] is not an object")
            ch = nd.get("children", [])
            if not isinstance(ch, list):
                doc.fail(f"nodes[{i}].children is not an array")
            for c in ch:
                if not isinstance(c, int) or isinstance(c, bool) or not 0 <= c < N:
                    doc.fail(f"nodes[{i}].children: node index {c!r} out of range")
                if c == i:
                    doc.fail(f"node {i} is its own child")
                if self.parent[c] != -1:
                    doc.fail(f"node {c} has two parents (nodes {self.parent[c]} and {i}); "
                             "glTF nodes form trees")
                self.parent[c] = i
            self.children.append(list(ch))
            name = nd.get("name")
            self.raw_names.append(name if isinstance(name, str) and name != "" else None)
            if "matrix" in nd:
                m = num_list(doc, nd["matrix"], 16, f"nodes[{i}].matrix").reshape(4, 4).T
                self.t[i], self.r[i], self.s[i] = _decompose(doc, m, f"nodes[{i}].matrix")
            else:
                if "translation" in nd:
                    self.t[i] = num_list(doc, nd["translation"], 3, f"nodes[{i}].translation")
                if "rotation" in nd:
                    q = num_list(doc, nd["rotation"], 4, f"nodes[{i}].rotation")[[3, 0, 1, 2]]
                    if np.linalg.norm(q) < 1e-6:
                        doc.fail(f"nodes[{i}].rotation is a zero quaternion")
                    self.r[i] = q / np.linalg.norm(q)
                if "scale" in nd:
                    self.s[i] = num_list(doc, nd["scale"], 3, f"nodes[{i}].scale")
        # With one parent per node, a node unreachable from the top-level
        # nodes sits on a cycle of parents (O(N), unlike walking up from each).
        seen = np.zeros(N, bool)
        stack = [i for i in range(N) if self.parent[i] < 0]
        while stack:
            n = stack.pop()
            seen[n] = True
            stack.extend(self.children[n])
        if not np.all(seen):
            doc.fail(f"node {int(np.argmin(seen))} is in a cycle of parents")

    def local(self, i) -> np.ndarray:
        return compose_trs(self.t[i], self.r[i], self.s[i])

    def path_to_top(self, i) -> list:
        """Ancestors of ``i`` (excluded), top-level node first."""
        out = []
        p = self.parent[i]
        while p >= 0:
            out.append(int(p))
            p = self.parent[p]
        return out[::-1]

    def world(self, i) -> np.ndarray:
        m = np.eye(4)
        for a in self.path_to_top(i) + [i]:
            m = m @ self.local(a)
        return m


def _decompose(doc, m, where):
    """Affine (4,4) -> (t, q wxyz, s); shear is lost (glTF forbids it)."""
    a = m[:3, :3]
    s = np.linalg.norm(a, axis=0)
    if np.any(s < 1e-12):
        return m[:3, 3].copy(), np.array([1.0, 0, 0, 0]), s
    if np.linalg.det(a) < 0:
        s[0] = -s[0]
    return m[:3, 3].copy(), mat3_to_quat(a / s), s


def _polar(a):
    """Nearest rotation (quaternion) and geometric-mean scale of 3x3 ``a (...,3,3)``."""
    u, sv, vt = np.linalg.svd(a)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= d[..., None]
    q = mat3_to_quat(u @ vt)
    scale = np.cbrt(np.abs(np.linalg.det(a)))
    return q, scale


# ---------------------------------------------------------------- skeleton
def _unique_names(raw, node_ids):
    """Stable unique names: unnamed -> joint_<node>; repeats -> name_<node>."""
    taken = set(n for n in raw if n is not None)
    out, used = [], set()
    for n, nid in zip(raw, node_ids):
        if n is not None and n not in used:
            out.append(n)
            used.add(n)
            continue
        base = f"joint_{nid}" if n is None else f"{n}_{nid}"
        cand, k = base, 1
        while cand in used or (cand in taken and cand != n):
            cand, k = f"{base}_{k}", k + 1
        out.append(cand)
        used.add(cand)
    return out


def _joint_set(nodes: _Nodes, joints: list):
    """Skeleton node order (pre-order, -1 = synthetic root) and parent indices."""
    groups: dict = {}
    for j in joints:
        path = nodes.path_to_top(j) + [j]
        groups.setdefault(path[0], []).append(path)
    members = set()
    tops = []
    for top, paths in groups.items():
        # Lowest common ancestor: the longest common prefix of the paths.
        n = min(len(p) for p in paths)
        k = 0
        while k < n and all(p[k] == paths[0][k] for p in paths):
            k += 1
        lca_depth = k - 1
        tops.append(paths[0][lca_depth])
        for p in paths:
            members.update(p[lca_depth:])
    order, parents = [], []
    synthetic = len(tops) > 1
    if synthetic:
        order.append(-1)
        parents.append(-1)
    pos = {}
    stack = [(t, 0 if synthetic else -1) for t in sorted(tops, reverse=True)]
    while stack:
        n, par = stack.pop()
        pos[n] = len(order)
        order.append(n)
        parents.append(par)
        kids = [c for c in nodes.children[n] if c in members]
        for c in reversed(kids):
            stack.append((c, pos[n]))
    return order, np.asarray(parents, np.int64)


class _Rig:
    """Skeleton construction and the per-joint folding/scale bookkeeping."""

    def __init__(self, doc: GltfFile, nodes: _Nodes, joints: list):
        self.doc, self.nodes = doc, nodes
        order, parents = _joint_set(nodes, joints)
        self.order = np.asarray(order, np.int64)
        self.parents = parents
        J = len(order)
        self.J = J
        self.jindex = {int(n): k for k, n in enumerate(order) if n >= 0}
        # Joints whose node parent is not in the skeleton: their ancestors'
        # transform is folded into them.
        self.folded = [k for k in range(J) if order[k] >= 0 and (parents[k] < 0 or order[parents[k]] < 0)]
        self.fold_chain = {k: nodes.path_to_top(int(order[k])) for k in self.folded}
        raw = ["__root__" if n < 0 else nodes.raw_names[n] for n in order]
        self.names = _unique_names(raw, [("root" if n < 0 else int(n)) for n in order])
        # Uniform scale per joint (geometric mean where non-uniform).
        s_nodes = nodes.s[np.maximum(self.order, 0)]
        s_nodes[self.order < 0] = 1.0
        s_uni = np.cbrt(np.abs(np.prod(s_nodes, axis=1)))
        nonuni = np.abs(s_nodes - s_uni[:, None]).max(axis=1) > 1e-4 * np.maximum(s_uni, 1e-12)
        if np.any(nonuni):
            bad = [self.names[k] for k in np.nonzero(nonuni)[0][:3]]
            warnings.warn(f"{doc.path}: non-uniform scale on joint(s) {', '.join(bad)} "
                          "approximated by a uniform one (rest-pose skinning stays exact)",
                          GltfWarning, stacklevel=4)
        self.s_uni = s_uni
        for k in self.folded:
            sv = np.linalg.svd(self.anc_world_rest(k)[:3, :3], compute_uv=False)
            if sv.max() - sv.min() > 1e-4 * max(sv.max(), 1e-12):
                warnings.warn(f"{doc.path}: the nodes above joint {self.names[k]!r} scale it "
                              "non-uniformly; folded into the root as a uniform scale "
                              "(rest-pose skinning stays exact)", GltfWarning, stacklevel=4)

    def pose(self, t_nodes, r_nodes, anc_world=None):
        """Node TRS -> our local rotations and translations.

        t_nodes/r_nodes: ``(..., J, 3/4)`` node translations / wxyz rotations
        in skeleton order (synthetic root: anything).  anc_world: dict joint ->
        ``(..., 4, 4)`` world matrix of the folded ancestors (rest if None).
        Returns ``(local_rot (..., J, 4), local_t (..., J, 3), cum_scale (J,))``.
        """
        rot = np.array(r_nodes, dtype=np.float64)
        tr = np.array(t_nodes, dtype=np.float64)
        cum = np.ones(self.J)
        anc_scale = {}
        for k in self.folded:
            g = self.anc_world_rest(k) if anc_world is None or k not in anc_world else anc_world[k]
            q, sc = _polar(g[..., :3, :3])
            rot[..., k, :] = qmul(q, rot[..., k, :])
            tr[..., k, :] = np.einsum("...ij,...j->...i", g[..., :3, :3], tr[..., k, :]) + g[..., :3, 3]
            # The rest scale of the ancestors, also when they are animated: an
            # animated scale is the motion's local_scale (see _read_animations).
            anc_scale[k] = float(np.cbrt(abs(np.linalg.det(self.anc_world_rest(k)[:3, :3]))))
        if self.order[0] < 0:
            rot[..., 0, :] = (1.0, 0.0, 0.0, 0.0)
            tr[..., 0, :] = 0.0
        for k in range(self.J):  # O(J) scalar bookkeeping, not over frames
            p = self.parents[k]
            cum[k] = anc_scale.get(k, cum[p] if p >= 0 else 1.0) * self.s_uni[k]
        # A uniform scale of a joint scales the translations of its children
        # (folded joints already carry their ancestors' scale through G_anc).
        inner = np.array([k for k in range(1, self.J) if k not in anc_scale], np.int64)
        if inner.size and np.any(cum[self.parents[inner]] != 1.0):
            tr[..., inner, :] *= cum[self.parents[inner]][:, None]
        return rot, tr, cum

    def anc_world_rest(self, k) -> np.ndarray:
        m = np.eye(4)
        for a in self.fold_chain[k]:
            m = m @ self.nodes.local(a)
        return m

    def rest_trs(self):
        idx = np.maximum(self.order, 0)
        return self.nodes.t[idx].copy(), self.nodes.r[idx].copy()

    def end_sites(self, cum) -> tuple:
        """Leaf tips: child nodes of joints that are no joint, hold no mesh,
        camera, skin or children (what our writer emits for BVH End Sites, and
        what exporters' "leaf bones" look like).  Returns (parents, offsets)."""
        nodes_json = self.doc.array("nodes")
        par, off = [], []
        for k, n in enumerate(self.order):
            if n < 0:
                continue
            for c in self.nodes.children[int(n)]:
                nd = nodes_json[c]
                if c in self.jindex or self.nodes.children[c] or any(key in nd for key in ("mesh", "camera", "skin")):
                    continue
                par.append(k)
                off.append(self.nodes.t[c] * cum[k])
        return np.asarray(par, np.int64), np.asarray(off, np.float64).reshape(-1, 3)

    def skeleton(self) -> Skeleton:
        t, r = self.rest_trs()
        rot, tr, cum = self.pose(t, r)
        end_par, end_off = self.end_sites(cum)
        try:
            return Skeleton(tuple(self.names), self.parents, tr, rot, end_par, end_off,
                            unit="m", scale_to_m=1.0)
        except SkeletonError as e:
            self.doc.fail(f"skeleton: {e}")

    def gltf_world_rest(self) -> np.ndarray:
        """glTF world matrices ``(J, 4, 4)`` of the skeleton's nodes at rest."""
        out = np.empty((self.J, 4, 4))
        for k, n in enumerate(self.order):
            if n < 0:
                out[k] = np.eye(4)
            else:
                p = self.parents[k]
                loc = self.nodes.local(int(n))
                out[k] = (self.anc_world_rest(k) if k in self.fold_chain else out[p]) @ loc
        return out


# -------------------------------------------------------------- animations
def _sample(times, values, interp, t, is_rot):
    """Evaluate one sampler at times ``t (F,)``: ``(F, C)``.

    times ``(K,)`` increasing; values ``(K, C)`` (LINEAR/STEP) or ``(K, 3, C)``
    (CUBICSPLINE: in-tangent, value, out-tangent).  Rotations are wxyz.
    """
    K = times.shape[0]
    if K == 1:
        v = values[:, 1] if interp == "CUBICSPLINE" else values
        return np.broadcast_to(v[0], (t.shape[0], v.shape[-1])).copy()
    if interp == "STEP":
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 1)
        return values[i].copy()
    i0 = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 2)
    t0, t1 = times[i0], times[i0 + 1]
    dt = t1 - t0
    u = np.clip((t - t0) / np.where(dt > 0, dt, 1.0), 0.0, 1.0)
    if interp == "LINEAR":
        if is_rot:
            return qslerp(values[i0], values[i0 + 1], u)
        return values[i0] + (values[i0 + 1] - values[i0]) * u[:, None]
    # CUBICSPLINE: p(u) = h00 v0 + h10 dt b0 + h01 v1 + h11 dt a1 (glTF spec).
    u2, u3 = u * u, u * u * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = u3 - 2 * u2 + u
    h01 = -2 * u3 + 3 * u2
    h11 = u3 - u2
    v0, b0 = values[i0, 1], values[i0, 2]
    v1, a1 = values[i0 + 1, 1], values[i0 + 1, 0]
    d = dt[:, None]
    out = h00[:, None] * v0 + (h10[:, None] * d) * b0 + h01[:, None] * v1 + (h11[:, None] * d) * a1
    return qnormalize(out) if is_rot else out


def _read_sampler(doc, anim_i, s_i, smp, path):
    where = f"animations[{anim_i}].samplers[{s_i}]"
    interp = smp.get("interpolation", "LINEAR")
    if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
        doc.fail(f"{where}: interpolation {interp!r} unknown")
    times = doc.accessor(smp.get("input"), where + " input", ("SCALAR",))[:, 0]
    if np.any(np.diff(times) < 0):
        k = int(np.nonzero(np.diff(times) < 0)[0][0]) + 1
        doc.fail(f"{where}: key times decrease at key {k} ({times[k - 1]} then {times[k]})")
    C = 4 if path == "rotation" else 3
    vals = doc.accessor(smp.get("output"), where + " output", ("VEC4",) if C == 4 else ("VEC3",))
    K = times.shape[0]
    mult = 3 if interp == "CUBICSPLINE" else 1
    if vals.shape[0] != K * mult:
        doc.fail(f"{where}: {vals.shape[0]} output values for {K} key times "
                 f"({interp} needs {K * mult})")
    if C == 4:
        vals = vals[:, [3, 0, 1, 2]]
        if interp != "CUBICSPLINE":
            if np.any(np.linalg.norm(vals, axis=1) < 1e-6):
                doc.fail(f"{where}: output holds a zero quaternion")
            vals = qnormalize(vals)
    if interp == "CUBICSPLINE":
        vals = vals.reshape(K, 3, C)
    return times, vals, interp


def _unique_anim_names(anims):
    out, used = [], set()
    for i, a in enumerate(anims):
        n = a.get("name") if isinstance(a, dict) else None
        n = n if isinstance(n, str) and n else f"animation{i}"
        if n in used:
            n2, k = f"{n}_{i}", 1
            while n2 in used:
                n2, k = f"{n}_{i}_{k}", k + 1
            n = n2
        used.add(n)
        out.append(n)
    return out


def _read_animations(doc, nodes: _Nodes, rig: _Rig, skel: Skeleton, fps: float) -> dict:
    anims = doc.array("animations")
    names = _unique_anim_names(anims)
    # Nodes whose channels matter: skeleton joints and the folded ancestors.
    anc_nodes = sorted({a for k in rig.folded for a in rig.fold_chain[k]})
    t_rest, r_rest = rig.rest_trs()
    size = max(skel.height(), 1e-9)
    out = {}
    for ai, an in enumerate(anims):
        if not isinstance(an, dict):
            doc.fail(f"animations[{ai}] is not an object")
        smps = an.get("samplers", [])
        chans = an.get("channels", [])
        if not isinstance(smps, list) or not isinstance(chans, list):
            doc.fail(f"animations[{ai}]: samplers/channels are not arrays")
        used = []
        tmax = 0.0
        for ci, ch in enumerate(chans):
            if not isinstance(ch, dict) or not isinstance(ch.get("target"), dict):
                doc.fail(f"animations[{ai}].channels[{ci}] has no target")
            tgt = ch["target"]
            node, path = tgt.get("node"), tgt.get("path")
            if path not in ("translation", "rotation", "scale", "weights"):
                doc.fail(f"animations[{ai}].channels[{ci}]: target path {path!r} unknown")
            if node is None or path == "weights":
                continue
            if not isinstance(node, int) or isinstance(node, bool) or not 0 <= node < nodes.N:
                doc.fail(f"animations[{ai}].channels[{ci}]: node {node!r} out of range")
            if node not in rig.jindex and node not in anc_nodes:
                continue  # outside the skeleton
            si = ch.get("sampler")
            if not isinstance(si, int) or isinstance(si, bool) or not 0 <= si < len(smps) or not isinstance(smps[si], dict):
                doc.fail(f"animations[{ai}].channels[{ci}]: sampler {si!r} out of range")
            times, vals, interp = _read_sampler(doc, ai, si, smps[si], path)
            tmax = max(tmax, float(times[-1]))
            used.append((node, path, times, vals, interp))
        F = resample_count(tmax, fps)
        if F > _MAX_FRAMES or F * rig.J > _MAX_FRAMES * 20:
            doc.fail(f"animation {names[ai]!r} lasts {tmax:g} s: {F} frames at {fps:g} fps is too many")
        rate = fit_rate(tmax, F, fps)   # the last frame lands on the last key
        t = np.minimum(np.arange(F) / rate, tmax)
        tr = np.broadcast_to(t_rest, (F, rig.J, 3)).copy()
        rr = np.broadcast_to(r_rest, (F, rig.J, 4)).copy()
        anc_t = {a: np.broadcast_to(nodes.t[a], (F, 3)).copy() for a in anc_nodes}
        anc_r = {a: np.broadcast_to(nodes.r[a], (F, 4)).copy() for a in anc_nodes}
        anc_s = {}   # ancestors whose scale is animated
        anc_animated = False
        trans_animated = np.zeros(rig.J, bool)
        scale = None
        for node, path, times, vals, interp in used:
            if path == "scale":
                v = _sample(times, vals, interp, t, False)
                if node in rig.jindex:
                    # Relative to the uniform rest scale baked into the offsets
                    # (see Motion.local_scale): exact glTF skinning when the
                    # rest scale is uniform, as the module doc explains.
                    k = rig.jindex[node]
                    if scale is None:
                        scale = np.ones((F, rig.J, 3))
                    scale[:, k] = v / (rig.s_uni[k] if rig.s_uni[k] != 0 else 1.0)
                    continue
                anc_s[node] = v       # above the skeleton: folded into the root below
                anc_animated = True
                continue
            v = _sample(times, vals, interp, t, path == "rotation")
            if node in rig.jindex:
                k = rig.jindex[node]
                if path == "rotation":
                    rr[:, k] = v
                else:
                    tr[:, k] = v
                    trans_animated[k] = True
            else:
                anc_animated = True
                (anc_r if path == "rotation" else anc_t)[node][:] = v
        anc_world = None
        if anc_animated:
            anc_world = {}
            for k in rig.folded:
                m = np.broadcast_to(np.eye(4), (F, 4, 4)).copy()
                for a in rig.fold_chain[k]:
                    loc = compose_trs(anc_t[a], anc_r[a], anc_s.get(a, nodes.s[a])) if a in anc_t else nodes.local(a)
                    m = m @ loc
                anc_world[k] = m
        rot, lt, _ = rig.pose(tr, rr, anc_world)
        if anc_s:
            # An animated scale above the skeleton scales each folded joint's
            # frame by its ratio to the rest (uniform: its geometric mean).
            for k in rig.folded:
                sv = np.linalg.svd(anc_world[k][:, :3, :3], compute_uv=False)
                rest = np.cbrt(abs(np.linalg.det(rig.anc_world_rest(k)[:3, :3])))
                if np.abs(sv.max(1) - sv.min(1)).max() > 1e-4 * max(sv.max(), 1e-12):
                    warnings.warn(f"{doc.path}: animation {names[ai]!r} scales the nodes above joint "
                                  f"{rig.names[k]!r} non-uniformly; applied as a uniform scale",
                                  GltfWarning, stacklevel=3)
                ratio = np.cbrt(np.prod(sv, axis=1)) / (rest if rest > 0 else 1.0)
                if np.abs(ratio - 1.0).max() > 0:
                    if scale is None:
                        scale = np.ones((F, rig.J, 3))
                    scale[:, k] *= ratio[:, None]
        local_pos = None
        nonroot = trans_animated.copy()
        nonroot[0] = False
        if np.any(nonroot):
            dev = np.abs(lt[:, nonroot] - skel.offsets[nonroot]).max()
            if dev > 1e-5 * size:
                local_pos = lt
        if scale is not None and np.abs(scale - 1.0).max() <= 1e-4:
            # Channels that hold the rest scale (Blender and Godot bake one on
            # every bone, off by float32 noise up to ~1e-5: 0.01 mm on a 1 m
            # figure): keep the rigid path.
            scale = None
        try:
            out[names[ai]] = Motion(skel, rate, rot, lt[:, 0].copy(), local_pos, names[ai], scale)
        except MotionError as e:
            doc.fail(f"animation {names[ai]!r}: {e}")
    return out


def _scene_nodes(doc, nodes: _Nodes) -> list:
    """Nodes of the default scene in depth-first order (all roots if no scene)."""
    scenes = doc.array("scenes")
    si = doc.js.get("scene", 0 if scenes else None)
    if si is not None and scenes:
        roots = doc.item("scenes", si, "scene").get("nodes", [])
        if not isinstance(roots, list) or not all(isinstance(r, int) and 0 <= r < nodes.N for r in roots):
            doc.fail(f"scenes[{si}].nodes holds an invalid node index")
    else:
        roots = [i for i in range(nodes.N) if nodes.parent[i] < 0]
    out, stack = [], list(reversed(roots))
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(reversed(nodes.children[n]))
    return out


def _human_bone_nodes(doc, nodes: _Nodes) -> list | None:
    """The humanoid bones' nodes of a VRM file, or None when it names none.

    A VRM Animation (``.vrma``, ``VRMC_vrm_animation``) has no skin: its
    ``humanoid.humanBones`` map (bone name -> ``{"node": i}``) says which nodes
    are the skeleton; the file's other nodes (expressions, lookAt targets)
    are not joints.  VRM 1.0 avatars (``VRMC_vrm``) carry the same map and VRM
    0.x (``VRM``) a list of ``{"bone", "node"}``; they have skins, so this only
    matters for one saved without.  Nodes in file order."""
    ext = doc.js.get("extensions")
    if not isinstance(ext, dict):
        return None
    found = []
    for key in ("VRMC_vrm_animation", "VRMC_vrm", "VRM"):
        hum = ext.get(key, {}).get("humanoid") if isinstance(ext.get(key), dict) else None
        bones = hum.get("humanBones") if isinstance(hum, dict) else None
        items = bones.values() if isinstance(bones, dict) else bones if isinstance(bones, list) else ()
        for b in items:
            n = b.get("node") if isinstance(b, dict) else None
            if isinstance(n, int) and not isinstance(n, bool):
                if not 0 <= n < nodes.N:
                    doc.fail(f"extensions.{key}.humanoid.humanBones: node index {n} out of range")
                found.append(n)
        if found:
            break
    return sorted(set(found)) or None


# ------------------------------------------------------------------ public
def read_gltf(path, fps: float = 30.0) -> GltfAsset:
    """Load a ``.glb``/``.gltf`` file (see the module docstring).

    fps: frame rate the animations are resampled at (> 0).
    Raises :class:`~morphplayer.errors.InputError` for bad input.
    """
    path = Path(path)
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(path, f"fps must be a positive number, got {fps}")
    doc = open_gltf(path)
    try:
        return _read(doc, float(fps))
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as e:
        # Safety net for JSON shapes the explicit checks above do not cover.
        raise InputError(path, f"malformed glTF ({type(e).__name__}: {e})") from None


def _read(doc: GltfFile, fps: float) -> GltfAsset:
    nodes = _Nodes(doc)
    if nodes.N == 0:
        doc.fail("file has no nodes")
    scene = _scene_nodes(doc, nodes)
    skins = doc.array("skins")
    mesh_nodes = [n for n in scene if "mesh" in doc.js["nodes"][n]]
    skin_i = None
    for n in mesh_nodes:
        if "skin" in doc.js["nodes"][n]:
            skin_i = doc.js["nodes"][n]["skin"]
            break
    if skin_i is None and skins:
        skin_i = 0
    char_skins = {}   # skin index -> skin: the loaded one and those sharing its bones
    if skin_i is not None:
        skin = _checked_skin(doc, nodes, skin_i)
        char_skins[skin_i] = skin
        joints = list(skin["joints"])
        # Other skins of meshes in the scene that share a joint with these are
        # the same character's (VRM avatars: one skin per body part).
        grew = True
        while grew:
            grew = False
            for n in mesh_nodes:
                si = doc.js["nodes"][n].get("skin")
                if si is None or si in char_skins:
                    continue
                other = _checked_skin(doc, nodes, si)
                if set(other["joints"]) & set(joints):
                    char_skins[si] = other
                    joints += [j for j in other["joints"] if j not in set(joints)]
                    grew = True
    else:
        skin = None
        joints = _human_bone_nodes(doc, nodes) or list(scene) or list(range(nodes.N))
    rig = _Rig(doc, nodes, joints)
    skel = rig.skeleton()
    asset = GltfAsset(doc.path, skel, joint_nodes=rig.order.copy())
    asset.animations = _read_animations(doc, nodes, rig, skel, fps)

    # Our FK rest matrices F_j and glTF's G_j (with the scale we fold out).
    wr, wp = fk(skel, skel.rest_rot, skel.offsets[0])
    F = world_matrices(wr, wp)
    G = rig.gltf_world_rest()
    Finv = np.linalg.inv(F)

    static = []
    groups = {}   # skin index -> (skin_i, skin, primitives, first mesh node)
    for n in mesh_nodes:
        nd = doc.js["nodes"][n]
        mi = nd["mesh"]
        m = doc.item("meshes", mi, f"nodes[{n}]")
        prs = m.get("primitives")
        if not isinstance(prs, list) or not prs:
            doc.fail(f"meshes[{mi}] has no primitives")
        uses_skin = nd.get("skin") in char_skins
        prims = []
        for pi, pr in enumerate(prs):
            if not isinstance(pr, dict):
                doc.fail(f"meshes[{mi}].primitives[{pi}] is not an object")
            p = read_primitive(doc, mi, pi, pr, uses_skin)
            if p is not None:
                prims.append(p)
        if not prims:
            continue
        if uses_skin:
            g = groups.setdefault(nd["skin"], (nd["skin"], char_skins[nd["skin"]], [], n))
            g[2].extend(prims)
        elif "skin" in nd:
            warnings.warn(f"{doc.path}: mesh node {n} uses skins[{nd['skin']}], not the loaded "
                          f"skins[{skin_i}]; it is left out", GltfWarning, stacklevel=3)
        else:
            merged = merge_primitives(doc, prims, False)
            w = nodes.world(n)
            p = merged["positions"] @ w[:3, :3].T + w[:3, 3]
            nr = None if merged["normals"] is None else transform_normals(w, merged["normals"])
            static.append(StaticMesh(positions=p.astype(np.float32),
                                     triangles=merged["triangles"].astype(np.int32),
                                     normals=None if nr is None else nr.astype(np.float32),
                                     color=merged["base_color"],
                                     name=str(m.get("name") or nd.get("name") or f"mesh{mi}")))
    asset.static_meshes = static

    if groups:
        # The loaded skin first: its B is the asset's bind matrix.
        order = sorted(groups.values(), key=lambda g: g[0] != skin_i)
        asset.mesh, asset.bind_matrix = build_skinned_mesh(doc, rig, skel, order, nodes, F, Finv, G)
    return asset


def _checked_skin(doc, nodes: _Nodes, si) -> dict:
    skin = doc.item("skins", si, "skin")
    joints = skin.get("joints")
    if not isinstance(joints, list) or not joints:
        doc.fail(f"skins[{si}] has no joints")
    for j in joints:
        if not isinstance(j, int) or isinstance(j, bool) or not 0 <= j < nodes.N:
            doc.fail(f"skins[{si}].joints: node index {j!r} out of range")
    if len(set(joints)) != len(joints):
        doc.fail(f"skins[{si}] lists a joint twice")
    return skin
