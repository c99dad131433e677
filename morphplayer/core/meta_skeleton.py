"""Meta-skeleton (paper 4.1): the union of two skeletons A and B.

The morph from A to B animates one skeleton that holds the joints of both.
:func:`build_meta_skeleton` makes it from an :class:`~.alignment.Alignment`
(a validated correspondence plus the aligned rest poses), once; the blend
(:mod:`.morph`) only reads the index arrays and constants it precomputes.

Meta joints
    - one per *primary* pair ``(a, b)`` (kind ``"pair"``);
    - one per A joint in no primary pair (kind ``"a"``: it exists on side A
      only and shrinks away during the morph), one per B joint in none (kind
      ``"b"``: it grows in).
    Many-to-one pairs (several joints of one side -> one joint of the other,
    e.g. a human's two legs -> a fish's tail, or the fish's tail -> both legs,
    a one-to-many map; either side may be the many): the *shallowest* joint of the
    many (ties: the lowest index, i.e. first in depth-first order) is the
    primary and pairs with the one; the others become one-side joints of
    their side (they keep their own motion on their side, follow their
    anchor rigidly on the other, and shrink away / grow in).

Hierarchy (``parents[j] < j``, depth-first order, so :func:`.fk.fk` works)
    The *anchor* of a pair is its nearest paired ancestor; it must be the same
    pair on both sides, otherwise the map is refused (a ``MetaSkeletonError``
    naming the pairs: the meta-skeleton would be ambiguous).  Between a pair
    and its anchor, the unpaired joints on A's path come first, then those on
    B's path, then the pair (pairs with no anchor: A's joints above them, then
    B's).  Every other one-side joint hangs from the meta joint of its own
    parent.  The result is checked: walking up from any joint of side ``s``,
    the first meta joint that has a side-``s`` joint is its parent's; maps
    that cannot satisfy this on both sides (one-side joints shared by pairs
    that need them in different orders) are refused, naming the pairs.

Frames and constants (``s`` = side A or B, stacked on the first axis)
    The common rest pose is the aligned one: A's and B's rest poses from the
    alignment (whichever side was its target is in its aligned rest pose), in
    which corresponding bones point the same way.  A meta joint's rest world
    rotation ``G_rest[m]`` is its A joint's rest world rotation where it has
    one, else its B joint's (aligned).  On side ``s`` a meta joint follows
    ``src[s, m]``: its own side-``s`` joint, else that of its nearest meta
    ancestor that has one (above a side's root: that root).  With
    ``q[s, m] = inv(W_s_rest[src]) G_rest[m]``, a pose of side ``s`` with
    world rotations ``W_s`` puts meta joint ``m`` at ``G_s[m] = W_s[src] q[s, m]``:
    for a pair, B's rotation change from its aligned rest applied to A's rest
    frame (C_B = W_B inv(W_B_aligned) W_A_rest); a joint missing on a side
    keeps its rest relation to the meta joint it follows.
    The meta *local* rotation on side ``s`` is then
    ``L_s[m] = tr_rot[s, m] * l_s[rot_in[s, m]] * q[s, m]`` with
    ``tr_rot[s, m] = inv(q[s, parent])`` and ``l_s`` the side's sampled local
    rotations (``rot_in`` -1: identity, for joints missing on that side);
    the meta root takes the side root's rotation.
    The offset (bone) of meta joint ``m`` on side ``s`` is
    ``tr_rot[s, m] * t_s[trans_in[s, m]]`` (the side joint's local
    translation, rest or animated, in the meta parent's frame), and zero where
    ``trans_in`` is -1: joints missing on a side, and a side's root (its
    position is the meta root's position on that side).  ``length[s, m]`` is
    its rest length: zero on the side where the joint does not exist.

``skeleton`` is the meta-skeleton as a :class:`Skeleton` (names below,
``offsets`` and ``rest_rot`` of side A's rest, i.e. the pose at ``w = 0``;
end sites: A's then B's, at their rest offsets).  Names: a pair whose two
names agree keeps it, else ``"a/b"``; one-side joints keep theirs, prefixed
``A:``/``B:`` only where that would repeat a name; whitespace becomes ``_``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .alignment import Alignment, align
from .correspondence import MappingError
from .skeleton import Skeleton
from .meta_tree import AmbiguousTree, meta_conflict, meta_tree  # noqa: F401 - meta_conflict re-exported
from .quat import qconj, qidentity, qmul, qrot

__all__ = ["MetaSkeleton", "MetaSkeletonError", "build_meta_skeleton", "morph_alignment", "bind_for_morph", "meta_conflict", "SIDES"]

SIDES = ("a", "b")


class MetaSkeletonError(MappingError):
    """A map whose meta-skeleton would be ambiguous (names the pairs).

    ``drop``: the map's pairs (``(source name, target name)``), best first,
    whose removal resolves this conflict (the deeper of two anchors that
    disagree, else the pair that met the conflict; of two pairs under one
    unpaired joint, the one with fewer pairs below it); empty where no single
    pair is to blame."""
    drop: tuple = ()


@dataclass(frozen=True, eq=False)
class MetaSkeleton:
    """The union skeleton (see module docstring).  Shapes: M meta joints,
    JA / JB joints of A / B; arrays with a leading 2 are ``[side A, side B]``.

    - ``skeleton``: the meta :class:`Skeleton`;
    - ``a``, ``b``: A's and B's skeletons (original rest poses);
    - ``kind (M,)``: ``"pair"``, ``"a"`` or ``"b"``;
    - ``joint (2, M)``: each meta joint's A / B joint, -1 where none;
    - ``node_a (JA,)``, ``node_b (JB,)``: the meta joint of each A / B joint;
    - ``src (2, M)``: the side joint each meta joint follows on each side;
    - ``q (2, M, 4)``: ``G_s[m] = W_s[src[s, m]] * q[s, m]``;
    - ``tr_rot (2, M, 4)``: ``inv(q[s, parent[m]])`` (identity at the root);
    - ``rot_in (2, M)``: side joint whose local rotation enters ``L_s[m]``, -1 none;
    - ``trans_in (2, M)``: side joint whose local translation is the offset, -1 none;
    - ``offset (2, M, 3)``, ``length (2, M)``: rest offsets / bone lengths per side;
    - ``rest_world_rot (M, 4)``: ``G_rest``;
    - ``pairs``: primary ``(a, b)`` index pairs; ``demoted``: the non-primary
      pairs of many-to-one groups, ``(a, b)``, whose one-side joint left the pair;
    - ``top``: the shallowest paired meta joint (its root-most pair: the
      "hips" used for heading and re-alignment);
    - ``a_is_source``: whether A is the alignment's source side.
    """
    skeleton: Skeleton
    a: Skeleton
    b: Skeleton
    alignment: Alignment
    a_is_source: bool
    kind: tuple
    joint: np.ndarray
    node_a: np.ndarray
    node_b: np.ndarray
    src: np.ndarray
    q: np.ndarray
    tr_rot: np.ndarray
    rot_in: np.ndarray
    trans_in: np.ndarray
    offset: np.ndarray
    length: np.ndarray
    rest_world_rot: np.ndarray
    pairs: tuple
    demoted: tuple
    top: int

    @property
    def num_joints(self) -> int:
        return self.skeleton.num_joints

    @property
    def names(self) -> tuple:
        return self.skeleton.names

    @property
    def parents(self) -> np.ndarray:
        return self.skeleton.parents

    def side_skeleton(self, s: int) -> Skeleton:
        return self.a if s == 0 else self.b

    def node_of(self, s: int) -> np.ndarray:
        """Meta joint of each joint of side ``s`` (0 = A, 1 = B)."""
        return self.node_a if s == 0 else self.node_b

    def joint_names(self) -> list:
        """``[{"name", "a", "b"}]`` per meta joint (A/B names or None), as the report lists them."""
        out = []
        for m, n in enumerate(self.skeleton.names):
            a, b = int(self.joint[0, m]), int(self.joint[1, m])
            out.append({"name": n, "a": self.a.names[a] if a >= 0 else None,
                        "b": self.b.names[b] if b >= 0 else None})
        return out


# ------------------------------------------------------------------ helpers
def _fail(alignment: Alignment, msg: str, k_file: int | None = None, drop: tuple = ()):
    mp = alignment.bound.mapping
    line = mp.line_of(k_file) if k_file is not None else None
    err = MetaSkeletonError(mp.path or "<map>", msg, line)
    err.drop = tuple(drop)
    raise err


def _clean(name: str) -> str:
    return "_".join(str(name).split()) or "_"


def _file_pair_index(mapping, src_name: str, tgt_name: str):
    for k, p in enumerate(mapping.pairs):
        if p == (src_name, tgt_name):
            return k
    return None


def morph_alignment(bound) -> Alignment:
    """The alignment a morph's meta-skeleton is built on: the plain fit of
    branching joints (``align(bound, chain_fit=False)``).  Every unpaired joint
    is a meta-joint of its own, blended bone by bone, so per-bone agreement is
    what the blend needs; the chain-aware fit is for retargeting, where joints
    in no pair follow composite directions (DESIGN.md item 3).  One function so
    that the player, ``transition`` and the tests build the same rig."""
    return align(bound, chain_fit=False)


def build_meta_skeleton(alignment: Alignment, a_side: str = "source") -> MetaSkeleton:
    """The meta-skeleton of the alignment's two skeletons.

    ``a_side``: ``"source"`` when A (the clip the morph starts from) is the
    map's source skeleton, ``"target"`` when the map was written the other way
    (B -> A).  Raises :class:`MetaSkeletonError` for maps whose meta-skeleton
    would be ambiguous (see module docstring).
    """
    if a_side not in ("source", "target"):
        raise ValueError(f"a_side must be 'source' or 'target', not {a_side!r}")
    bound = alignment.bound
    a_is_source = a_side == "source"
    if a_is_source:
        A, B = bound.source, bound.target
        rest_w = (np.asarray(alignment.src_rest_rot), np.asarray(alignment.tgt_rest_rot))
        raw = list(zip(bound.src_idx.tolist(), bound.tgt_idx.tolist()))
    else:
        A, B = bound.target, bound.source
        rest_w = (np.asarray(alignment.tgt_rest_rot), np.asarray(alignment.src_rest_rot))
        raw = list(zip(bound.tgt_idx.tolist(), bound.src_idx.tolist()))
    skels = (A, B)
    mapping = bound.mapping

    def pair_label(a: int, b: int) -> str:
        sa, sb = (A.names[a], B.names[b]) if a_is_source else (B.names[b], A.names[a])
        k = _file_pair_index(mapping, sa, sb)
        pos = f"pair {k + 1} " if k is not None else "pair "
        return f"{pos}[{sa!r}, {sb!r}]"

    def pair_file_index(a: int, b: int):
        sa, sb = (A.names[a], B.names[b]) if a_is_source else (B.names[b], A.names[a])
        return _file_pair_index(mapping, sa, sb)

    try:
        primary, demoted, joint, parents, node_a, node_b, M = meta_tree(A, B, raw, pair_label, pair_file_index)
    except AmbiguousTree as e:
        def map_pair(a: int, b: int) -> tuple:
            """(source name, target name) of meta pair (A joint a, B joint b)."""
            return (A.names[a], B.names[b]) if a_is_source else (B.names[b], A.names[a])
        _fail(alignment, e.message + " (`morphplayer map suggest --for-morph` writes maps that nest alike)", e.k_file,
              [map_pair(*p) for p in e.drop])
    skels = (A, B)

    # ---- constants
    G_rest = np.where((joint[0] >= 0)[:, None], rest_w[0][np.maximum(joint[0], 0)],
                      rest_w[1][np.maximum(joint[1], 0)])
    src = np.zeros((2, M), np.int64)
    for s in range(2):
        for m in range(M):
            if joint[s, m] >= 0:
                src[s, m] = joint[s, m]
            elif parents[m] >= 0:
                src[s, m] = src[s, parents[m]]
            else:
                src[s, m] = 0  # above the side's root: follow that root
    q = np.stack([qmul(qconj(rest_w[s][src[s]]), G_rest) for s in range(2)])
    par_q = np.where((parents >= 0)[None, :, None], q[:, np.maximum(parents, 0)], qidentity((2, M)))
    tr_rot = qconj(par_q)
    rot_in = np.full((2, M), -1, np.int64)
    trans_in = np.full((2, M), -1, np.int64)
    for s in range(2):
        has = joint[s] >= 1  # the side's root (0) is placed by the meta root's position
        rot_in[s, has] = joint[s, has]
        trans_in[s, has] = joint[s, has]
        rot_in[s, 0] = 0  # the meta root takes the side root's rotation
    offset = np.zeros((2, M, 3))
    for s, skel in enumerate(skels):
        has = trans_in[s] >= 0
        offset[s, has] = qrot(tr_rot[s, has], skel.offsets[trans_in[s, has]])
    length = np.linalg.norm(offset, axis=-1)

    # ---- the meta Skeleton (side A's rest: w = 0)
    kinds = tuple("pair" if a >= 0 and b >= 0 else ("a" if a >= 0 else "b") for a, b in zip(joint[0], joint[1]))
    names = _names(joint, kinds, A, B)
    rest_local = qmul(tr_rot[0], q[0])  # inv(G_rest[parent]) G_rest[m]
    rest_local[0] = G_rest[0]
    offs = offset[0].copy()
    offs[0] = A.offsets[0]
    e_par = np.concatenate([node_a[A.end_parents], node_b[B.end_parents]]).astype(np.int64)
    e_off = np.concatenate([qrot(qconj(q[0, node_a[A.end_parents]]), A.end_offsets),
                            qrot(qconj(q[1, node_b[B.end_parents]]), B.end_offsets)]) if e_par.size else np.zeros((0, 3))
    meta = Skeleton(names, parents, offs, rest_local, e_par, e_off, None, A.unit, A.scale_to_m)
    top = int(min((m for m in range(M) if kinds[m] == "pair"), key=lambda m: meta.depth[m]))
    arrays = dict(joint=joint, node_a=node_a, node_b=node_b, src=src, q=q, tr_rot=tr_rot, rot_in=rot_in,
                  trans_in=trans_in, offset=offset, length=length, rest_world_rot=G_rest)
    for v in arrays.values():
        v.setflags(write=False)
    return MetaSkeleton(meta, A, B, alignment, a_is_source, kinds,
                        pairs=tuple((int(joint[0, m]), int(joint[1, m])) for m in range(M) if kinds[m] == "pair"),
                        demoted=tuple((int(a), int(b)) for a, b in sorted(demoted)), top=top, **arrays)


def _names(joint, kinds, A, B) -> tuple:
    raw = []
    for m, k in enumerate(kinds):
        a, b = int(joint[0, m]), int(joint[1, m])
        if k == "pair":
            na, nb = _clean(A.names[a]), _clean(B.names[b])
            raw.append(na if na == nb else f"{na}/{nb}")
        else:
            raw.append(_clean(A.names[a] if a >= 0 else B.names[b]))
    count: dict = {}
    for n in raw:
        count[n] = count.get(n, 0) + 1
    out, used = [], set()
    for m, n in enumerate(raw):
        if count[n] > 1 and kinds[m] != "pair":
            n = ("A:" if kinds[m] == "a" else "B:") + n
        base, i = n, 2
        while n in used:
            n = f"{base}.{i}"
            i += 1
        used.add(n)
        out.append(n)
    return tuple(out)


def bind_for_morph(mapping, skel_a: Skeleton, skel_b: Skeleton):
    """Bind ``mapping`` for a morph from A to B, whichever way it was written.

    Returns ``(bound, a_side)``: the :class:`~.correspondence.BoundMapping`
    (source -> target, as the map's pairs read) and ``"source"`` when A is the
    map's source skeleton, ``"target"`` when the map runs B -> A (so one map
    serves a morph and its way back).  A map that fits neither way raises the
    :class:`~.correspondence.MappingError` of the A -> B reading.
    """
    from .correspondence import bind_either_way
    return bind_either_way(mapping, skel_a, skel_b, flip="skeletons")
