"""The meta-skeleton's hierarchy (paper 3.4): which nodes it has and how they nest.

From two skeletons A, B and the map's pairs, :func:`meta_tree` picks the
primary pair of each many-to-one group, forms the nodes (pairs and each
side's unpaired joints), each node's parent and the depth-first order
(:mod:`.meta_skeleton`'s module doc: Hierarchy), or raises
:class:`AmbiguousTree` naming the pairs for which no such tree exists
(crossed ancestry, several roots, a cycle, a joint that cannot be placed).
:func:`meta_conflict` is that check alone, for code that repairs a map before
anything is built; the geometry (rest offsets and rotations from the
alignment) is :func:`.meta_skeleton.build_meta_skeleton`'s.
"""
from __future__ import annotations

import numpy as np

from .skeleton import Skeleton


class AmbiguousTree(Exception):
    """A map whose meta-skeleton would be ambiguous: ``message``, the file index
    of the pair to name (or None), the raw ``(a, b)`` pairs involved, and
    ``drop``: those whose removal resolves it, best first (empty where no
    single pair is to blame)."""

    def __init__(self, message, k_file=None, involved=(), drop=()):
        super().__init__(message)
        self.message, self.k_file = message, k_file
        self.involved, self.drop = tuple(involved), tuple(drop)


def _ambiguous(message, k_file=None, involved=(), drop=()):
    raise AmbiguousTree(message, k_file, involved, drop)


def meta_tree(A: Skeleton, B: Skeleton, raw, pair_label, pair_file_index):
    """The meta hierarchy of pairs ``raw`` (``[(a joint, b joint)]``): primary
    and demoted pairs, nodes, each side's joints' nodes, the meta joints'
    side joints and parents, depth-first (module doc: Hierarchy).  Raises
    :class:`AmbiguousTree` naming the pairs where no such tree exists."""
    skels = (A, B)
    # ---- primary pairs: in each many-to-one group the shallowest "many" joint
    by_a: dict = {}
    by_b: dict = {}
    for a, b in raw:
        by_a.setdefault(a, []).append(b)
        by_b.setdefault(b, []).append(a)
    primary, demoted = [], []
    for b, as_ in by_b.items():
        if len(as_) > 1:
            best = min(as_, key=lambda x: (A.depth[x], x))
            primary.append((best, b))
            demoted += [(x, b) for x in as_ if x != best]
    for a, bs in by_a.items():
        if len(bs) > 1:
            best = min(bs, key=lambda x: (B.depth[x], x))
            primary.append((a, best))
            demoted += [(a, x) for x in bs if x != best]
        elif len(by_b[bs[0]]) == 1:
            primary.append((a, bs[0]))
    primary.sort()
    pa = {a: k for k, (a, _) in enumerate(primary)}
    pb = {b: k for k, (_, b) in enumerate(primary)}

    # ---- nodes: pairs, then A-only, then B-only (renumbered depth-first below)
    node_of = (np.full(A.num_joints, -1, np.int64), np.full(B.num_joints, -1, np.int64))
    nodes = []  # (a joint, b joint)
    for a, b in primary:
        node_of[0][a] = node_of[1][b] = len(nodes)
        nodes.append((a, b))
    for j in range(A.num_joints):
        if node_of[0][j] < 0:
            node_of[0][j] = len(nodes)
            nodes.append((j, -1))
    for j in range(B.num_joints):
        if node_of[1][j] < 0:
            node_of[1][j] = len(nodes)
            nodes.append((-1, j))
    n_nodes = len(nodes)

    # ---- anchors and the unpaired chains between a pair and its anchor
    def walk(skel, j, paired):
        """(anchor pair index or None, unpaired joints on the way, top-down)."""
        chain = []
        p = skel.parents[j]
        while p >= 0 and p not in paired:
            chain.append(int(p))
            p = skel.parents[p]
        return (paired[p] if p >= 0 else None), chain[::-1]

    tparent = np.full(n_nodes, -2, np.int64)
    # one-side joints: from their own parent by default
    for m, (a, b) in enumerate(nodes):
        if a >= 0 and b < 0:
            tparent[m] = node_of[0][A.parents[a]] if A.parents[a] >= 0 else -1
        elif b >= 0 and a < 0:
            tparent[m] = node_of[1][B.parents[b]] if B.parents[b] >= 0 else -1
    override: dict = {}  # B-only node -> (new parent, pair that asked)
    for k, (a, b) in enumerate(primary):
        anc_a, chain_a = walk(A, a, pa)
        anc_b, chain_b = walk(B, b, pb)
        if anc_a != anc_b:
            def desc(anc, side):
                if anc is None:
                    return f"no mapped ancestor in {side}"
                return f"{pair_label(*primary[anc])} is its nearest mapped ancestor in {side}"
            drop = []
            if anc_a is not None and anc_b is not None:  # the deeper anchor first: it cuts in on one side
                (a1, _), (a2, _) = primary[anc_a], primary[anc_b]
                if A.is_ancestor(a1, a2):
                    drop.append(primary[anc_b])
                elif A.is_ancestor(a2, a1):
                    drop.append(primary[anc_a])
            drop.append((a, b))
            _ambiguous(f"the meta-skeleton would be ambiguous: {pair_label(a, b)}: "
                       f"{desc(anc_a, 'A (' + A.names[a] + ')')} but {desc(anc_b, 'B (' + B.names[b] + ')')}; "
                       f"pairs must nest the same way in both skeletons", pair_file_index(a, b),
                       [(a, b)] + [primary[x] for x in (anc_a, anc_b) if x is not None], drop)
        m = k  # pair k is node k
        if chain_b:
            first = node_of[1][chain_b[0]]
            want = node_of[0][chain_a[-1]] if chain_a else tparent[first]
            if first in override and override[first][0] != want:
                k2 = override[first][1]
                # Of the two, the one with fewer pairs below it is cheaper to leave out.
                two = sorted(((a, b), primary[k2]), key=lambda p: sum(A.is_ancestor(p[0], x) for x, _ in raw))
                _ambiguous(f"the meta-skeleton would be ambiguous: B joint {B.names[chain_b[0]]!r} lies above "
                           f"both {pair_label(*primary[k2])} and {pair_label(a, b)}, which have different "
                           f"unmapped A joints above them; map those joints, or unmap one of the pairs",
                           pair_file_index(a, b), [primary[k2], (a, b)], two)
            override[first] = (want, k)
            tparent[m] = node_of[1][chain_b[-1]]
        elif chain_a:
            tparent[m] = node_of[0][chain_a[-1]]
        else:
            tparent[m] = anc_a if anc_a is not None else -1
    for first, (want, _) in override.items():
        tparent[first] = want

    roots = np.nonzero(tparent == -1)[0]
    if roots.size != 1:
        names = [_node_label(nodes[r], A, B) for r in roots[:3]]
        _ambiguous(f"the meta-skeleton would have {roots.size} roots ({', '.join(names)}); "
                   f"map the two skeletons' roots or a joint above all mapped joints")

    # ---- depth-first order (children: A joints first in A order, then B-only in B order)
    kids = [[] for _ in range(n_nodes)]
    for m in range(n_nodes):
        if tparent[m] >= 0:
            kids[tparent[m]].append(m)
    key = [(0, a) if a >= 0 else (1, b) for a, b in nodes]
    order, stack, seen = [], [int(roots[0])], np.zeros(n_nodes, bool)
    while stack:
        m = stack.pop()
        if seen[m]:
            _ambiguous("the meta-skeleton would contain a cycle (the map nests joints inconsistently)")
        seen[m] = True
        order.append(m)
        stack += sorted(kids[m], key=lambda c: key[c], reverse=True)
    if len(order) != n_nodes:
        lost = [_node_label(nodes[m], A, B) for m in np.nonzero(~seen)[0][:3]]
        _ambiguous(f"the meta-skeleton would be ambiguous: {', '.join(lost)} cannot be placed "
                   f"(the map nests joints inconsistently)")
    new = np.empty(n_nodes, np.int64)
    new[np.array(order)] = np.arange(n_nodes)
    M = n_nodes
    joint = np.full((2, M), -1, np.int64)
    for old, (a, b) in enumerate(nodes):
        joint[0, new[old]] = a
        joint[1, new[old]] = b
    parents = np.array([new[tparent[o]] if tparent[o] >= 0 else -1 for o in order], np.int64)
    node_a = new[node_of[0]]
    node_b = new[node_of[1]]
    nodes_of = (node_a, node_b)

    # ---- check: each side's hierarchy is the meta hierarchy restricted to it
    for s, skel in enumerate(skels):
        for j in range(skel.num_joints):
            p = parents[nodes_of[s][j]]
            while p >= 0 and joint[s, p] < 0:
                p = parents[p]
            want = nodes_of[s][skel.parents[j]] if skel.parents[j] >= 0 else -1
            if p != want:
                side = "AB"[s]
                near = [pair_label(joint[0, x], joint[1, x]) for x in (p, want)
                        if x >= 0 and joint[0, x] >= 0 and joint[1, x] >= 0]
                extra = f" (pairs involved: {', '.join(near)})" if near else ""
                _ambiguous(f"the meta-skeleton would be ambiguous: {side} joint {skel.names[j]!r} "
                     f"cannot keep its parent{extra}", None,
                           [(int(joint[0, x]), int(joint[1, x])) for x in (p, want)
                            if x >= 0 and joint[0, x] >= 0 and joint[1, x] >= 0])

    return primary, demoted, joint, parents, node_a, node_b, M


def meta_conflict(A: Skeleton, B: Skeleton, pairs):
    """``None`` when pairs ``[(a joint, b joint)]`` of A and B make an
    unambiguous meta-skeleton, else ``(message, involved pairs)``: the check of
    :func:`build_meta_skeleton` without an alignment, for code that repairs a
    map (suggestion) before anything is built."""
    def label(a, b):
        return f"[{A.names[a]!r}, {B.names[b]!r}]"
    try:
        meta_tree(A, B, list(pairs), label, lambda a, b: None)
    except AmbiguousTree as e:
        return e.message, e.involved
    return None


def _node_label(node, A, B) -> str:
    a, b = node
    if a >= 0 and b >= 0:
        return f"[{A.names[a]!r}, {B.names[b]!r}]"
    return f"A joint {A.names[a]!r}" if a >= 0 else f"B joint {B.names[b]!r}"
