"""The skeleton of a glTF file: joints from skins/node trees (internal to
:mod:`morphplayer.io.gltf`, whose docstring states the conventions).

``Rig(doc, nodes, joints)`` takes the joint nodes (a skin's ``joints``, the
VRM humanoid bones, or the scene's nodes) and adds the fewest ancestors that
join them into one tree (a synthetic ``"__root__"``, node -1, when they sit
under different top-level nodes).  Skeleton order is depth-first pre-order
following the nodes' ``children``, so ``parents[j] < j``; ``order (J,)``
holds the glTF node of each joint and ``jindex`` maps node -> joint.

Non-joint ancestors of a joint whose parent is not in the skeleton (the
``folded`` joints, ancestors listed top first in ``fold_chain[k]``) are
folded into it: rotation ``Q_anc * r``, offset ``G_anc @ t``, so the
skeleton lives in the glTF scene's world space.  Scales are uniform per joint
(``s_uni (J,)``, the geometric mean, with a :class:`GltfWarning` where it is
not uniform) and baked into the offsets below.  Quaternions are wxyz, matrices
column-vector 4x4.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..core.quat import mat3_to_quat, qmul
from ..core.skeleton import Skeleton, SkeletonError
from .gltf_file import GltfFile, GltfWarning
from .gltf_nodes import Nodes


def _polar(a):
    """Nearest rotation (quaternion) and geometric-mean scale of 3x3 ``a (...,3,3)``."""
    u, sv, vt = np.linalg.svd(a)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= d[..., None]
    q = mat3_to_quat(u @ vt)
    scale = np.cbrt(np.abs(np.linalg.det(a)))
    return q, scale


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


def _joint_set(nodes: Nodes, joints: list):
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


class Rig:
    """Skeleton construction and the per-joint folding/scale bookkeeping."""

    def __init__(self, doc: GltfFile, nodes: Nodes, joints: list):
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
            # animated scale is the motion's local_scale (see
            # gltf_anim.read_animations).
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
