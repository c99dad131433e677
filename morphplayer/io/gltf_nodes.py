"""glTF node tree (internal to :mod:`morphplayer.io.gltf`).

``Nodes(doc)``: every node's parent, children and rest TRS, checked (one
parent per node, no cycles, indices in range).  Arrays are indexed by glTF
node: ``parent (N,)`` int64 (-1 for a top-level node), ``t (N, 3)``
translations, ``r (N, 4)`` unit rotations **wxyz** (glTF stores xyzw),
``s (N, 3)`` scales; a ``matrix`` node is decomposed into TRS (shear, which
glTF forbids, is lost).  Matrices are column-vector 4x4 (``world = parent @
local``).

Also the node selections the reader starts from: :func:`scene_nodes` (the
default scene, depth-first), :func:`human_bone_nodes` (a VRM humanoid map,
for files without a skin) and :func:`checked_skin`.
"""
from __future__ import annotations

import numpy as np

from ..core.quat import mat3_to_quat
from ..core.transforms import compose_trs
from .gltf_file import GltfFile, num_list

_MAX_NODES = 1_000_000  # more is not a real asset; the per-node loop stays ~seconds


class Nodes:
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


def scene_nodes(doc, nodes: Nodes) -> list:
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


def human_bone_nodes(doc, nodes: Nodes) -> list | None:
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


def checked_skin(doc, nodes: Nodes, si) -> dict:
    """``skins[si]`` once its ``joints`` are checked: a non-empty list of
    distinct node indices in range."""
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
