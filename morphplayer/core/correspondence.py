"""Skeleton correspondence (paper 3.1): which source joints drive which target joints.

A :class:`Mapping` is plain data, as the JSON mapping file holds it
(DESIGN.md): ``pairs`` of ``(source joint, target joint)`` names, optional
``twist`` degrees per target joint (about the target bone axis, applied after
the automatic alignment), optional file hints ``source``/``target``.  Several
pairs may share a target joint (many-to-one: its world rotation change is the
normalised average of theirs), or a source joint (one-to-many: each of its
target joints follows its world rotation change, each from its own aligned
rest, the paper's shark whose tail drives both of a man's legs); a joint in
no pair has no correspondence.  A map read the other way round
(:meth:`Mapping.reversed`) turns one-to-many into many-to-one and back.

:func:`bind_mapping` is the build step (ozz style): it validates a mapping
against two skeletons once and precomputes the index arrays the vectorised
transfer uses.  Bad mappings raise :class:`MappingError` (an
:class:`~morphplayer.errors.InputError`, so the command line prints one line
and exits 2) naming the offending pairs, and the map file's line where the
mapping was read from a file:

- an empty map;
- unknown joint names (with the closest names suggested);
- a map for other skeletons (most names unknown on a side; a swapped map is
  recognised as such);
- a pair listed twice;
- many-to-many: a pair whose source joint drives several target joints while
  its target joint is driven by several source joints (neither an average nor
  a copy, and the meta-skeleton has no one primary pair for it);
- crossed ancestry: ``a`` an ancestor of ``b`` in the source while ``map(b)``
  is an ancestor of ``map(a)`` in the target (the meta-skeleton would be
  ambiguous);
- a twist for a joint that is in no pair.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .skeleton import Skeleton

__all__ = ["Mapping", "BoundMapping", "MappingError", "bind_mapping", "bind_either_way", "identity_mapping",
           "ancestor_matrix"]


class MappingError(InputError):
    """A mapping that does not fit its skeletons (names the pairs and the file line)."""


@dataclass(frozen=True, eq=False)
class Mapping:
    """Correspondence pairs as data (see module docstring).

    pairs:  ``((source name, target name), ...)`` in file order.
    twist:  ``{target name: degrees}`` user twist offsets about the target bone axis.
    source, target: optional file hints (what the map was made for).
    confidence: optional per-pair confidences (0..1) from automatic suggestion.
    path:   the map file it came from (for messages), or None.
    lines:  optional 1-based line of each pair in that file.
    twist_lines: optional ``{target name: line}`` of each twist entry.
    align_pose: optional ``{"source"|"target": "rest" | "auto" | frame}``:
            the pose each side aligns on (:mod:`.pose_choice`).
    """
    pairs: tuple
    twist: dict = field(default_factory=dict)
    source: str | None = None
    target: str | None = None
    confidence: tuple | None = None
    path: str | None = None
    lines: tuple | None = None
    twist_lines: dict | None = None
    align_pose: dict | None = None

    def __post_init__(self):
        pairs = tuple((str(a), str(b)) for a, b in self.pairs)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "twist", {str(k): float(v) for k, v in dict(self.twist or {}).items()})
        if self.confidence is not None:
            conf = tuple(float(c) for c in self.confidence)
            if len(conf) != len(pairs):
                raise ValueError(f"{len(conf)} confidences for {len(pairs)} pairs")
            object.__setattr__(self, "confidence", conf)
        if self.lines is not None and len(self.lines) != len(pairs):
            raise ValueError(f"{len(self.lines)} line numbers for {len(pairs)} pairs")

    def line_of(self, k: int) -> int | None:
        return None if self.lines is None else self.lines[k]

    def reversed(self) -> "Mapping":
        """The same correspondence read the other way (target -> source).

        One-to-many pairs become many-to-one and back; twist offsets are
        about the *target* bone axis and do not carry over, so they are dropped.
        File lines are kept (the pairs are the file's, read the other way).
        """
        ap = {{"source": "target", "target": "source"}[k]: v for k, v in (self.align_pose or {}).items()}
        return Mapping(tuple((b, a) for a, b in self.pairs), {}, self.target, self.source,
                       self.confidence, self.path, self.lines, align_pose=ap or None)


def identity_mapping(source: Skeleton, target: Skeleton | None = None) -> Mapping:
    """Pairs every joint name the two skeletons share with itself (source order)."""
    target = source if target is None else target
    return Mapping(tuple((n, n) for n in source.names if n in target.index))


def ancestor_matrix(skel: Skeleton) -> np.ndarray:
    """``A (J, J)`` bool: ``A[a, b]`` is True when ``a`` is a strict ancestor
    of ``b`` (:meth:`Skeleton.ancestors`, cached and read-only)."""
    return skel.ancestors()


@dataclass(frozen=True, eq=False)
class BoundMapping:
    """A mapping validated against two skeletons, with its index arrays.

    Shapes (J source joints, T target joints, P pairs, M mapped target joints):
    - ``src_idx (P,)``, ``tgt_idx (P,)``: the pairs as indices, sorted by
      target joint (then source joint), so the pairs of one target are a run;
    - ``group_start (M,)``: index into the pairs where each run starts (for
      ``np.add.reduceat``); ``group_first (P,)``: for each pair, the index of
      its run's first pair (the sign reference of the quaternion average);
    - ``mapped_tgt (M,)``: mapped target joints, ascending (parents first);
    - ``tgt_src (T,)``: the first source joint of each target joint, -1 if none;
    - ``src_tgt (J,)``: the first (lowest) target joint of each source joint,
      -1 if none (a one-to-many source drives several: :meth:`targets_of`);
    - ``tgt_count (T,)``: how many source joints drive each target joint;
    - ``src_count (J,)``: how many target joints each source joint drives;
    - ``twist (T,)``: user twist offsets, radians.
    """
    mapping: Mapping
    source: Skeleton
    target: Skeleton
    src_idx: np.ndarray
    tgt_idx: np.ndarray
    group_start: np.ndarray
    group_first: np.ndarray
    mapped_tgt: np.ndarray
    tgt_src: np.ndarray
    src_tgt: np.ndarray
    tgt_count: np.ndarray
    src_count: np.ndarray
    twist: np.ndarray
    # Build results that depend on this binding alone (the alignment, the
    # transfer's tables): computed on first use, living as long as the binding.
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def num_pairs(self) -> int:
        return int(self.src_idx.shape[0])

    @property
    def many_to_one(self) -> bool:
        """True if some target joint is driven by several source joints."""
        return bool(np.any(self.tgt_count > 1))

    @property
    def one_to_many(self) -> bool:
        """True if some source joint drives several target joints."""
        return bool(np.any(self.src_count > 1))

    def sources_of(self, t: int) -> np.ndarray:
        """Source joints driving target joint ``t`` (empty if unmapped)."""
        return self.src_idx[self.tgt_idx == t]

    def targets_of(self, s: int) -> np.ndarray:
        """Target joints driven by source joint ``s``, ascending (empty if unmapped)."""
        return self.tgt_idx[self.src_idx == s]

    def kind(self, t: int) -> str:
        """``"one-to-one"``, ``"many-to-one"``, ``"one-to-many"`` (its source
        joint drives other target joints too) or ``"none"`` for target joint ``t``."""
        c = int(self.tgt_count[t])
        if c == 0:
            return "none"
        if c > 1:
            return "many-to-one"
        return "one-to-many" if self.src_count[self.tgt_src[t]] > 1 else "one-to-one"

    def named_pairs(self) -> list:
        """``[(source name, target name), ...]`` in bound (target) order."""
        sn, tn = self.source.names, self.target.names
        return [(sn[s], tn[t]) for s, t in zip(self.src_idx.tolist(), self.tgt_idx.tolist())]


# ----------------------------------------------------------------------------- binding
def _pair_label(mapping: Mapping, k: int) -> str:
    a, b = mapping.pairs[k]
    return f"pair {k + 1} [{a!r}, {b!r}]"


def _fail(mapping: Mapping, message: str, k: int | None = None):
    line = mapping.line_of(k) if k is not None else None
    raise MappingError(mapping.path or "<map>", message, line)


def _skel_label(skel: Skeleton, side: str) -> str:
    return f"the {side} skeleton ({skel.num_joints} joints: {', '.join(skel.names[:3])}...)"


def bind_mapping(mapping: Mapping, source: Skeleton, target: Skeleton) -> BoundMapping:
    """Validate ``mapping`` against ``source``/``target`` and precompute its indices.

    Raises :class:`MappingError` (see module docstring for what is refused).
    """
    P = len(mapping.pairs)
    if P == 0:
        _fail(mapping, "the map has no pairs (nothing would move)")
    # --- names: first decide whether this is a map for other skeletons at all
    s_known = np.array([a in source.index for a, _ in mapping.pairs])
    t_known = np.array([b in target.index for _, b in mapping.pairs])
    for side, known, skel, hint, pos in (("source", s_known, source, mapping.source, 0),
                                         ("target", t_known, target, mapping.target, 1)):
        if known.sum() * 2 < P and P >= 2:
            swapped = (sum(b in source.index for _, b in mapping.pairs) * 2 >= P
                       and sum(a in target.index for a, _ in mapping.pairs) * 2 >= P)
            made_for = f" (it says it was made for {hint!r})" if hint else ""
            if swapped and not (s_known.all() and t_known.all()):
                _fail(mapping, "the map is reversed: its source names belong to the target skeleton and its "
                               "target names to the source (swap the map's columns, or the source and the target)")
            unknown = [p[pos] for p, k in zip(mapping.pairs, known) if not k]
            _fail(mapping, f"the map is for other skeletons{made_for}: {len(unknown)} of its {P} {side} "
                           f"names are not in {_skel_label(skel, side)}, e.g. {', '.join(map(repr, unknown[:3]))}")
    for k, (a, b) in enumerate(mapping.pairs):
        for name, skel, side in ((a, source, "source"), (b, target, "target")):
            try:
                skel.joint(name)
            except KeyError as e:
                _fail(mapping, f"{_pair_label(mapping, k)}: {e.args[0]} in the {side} skeleton", k)
    src = np.array([source.index[a] for a, _ in mapping.pairs], np.int64)
    tgt = np.array([target.index[b] for _, b in mapping.pairs], np.int64)
    # --- duplicates and many-to-many (first offending pair wins, in file order)
    seen_pair: dict = {}
    for k, (s, t) in enumerate(zip(src.tolist(), tgt.tolist())):
        if (s, t) in seen_pair:
            _fail(mapping, f"{_pair_label(mapping, k)} repeats {_pair_label(mapping, seen_pair[(s, t)])}", k)
        seen_pair[(s, t)] = k
    n_src = np.bincount(src, minlength=source.num_joints)
    n_tgt = np.bincount(tgt, minlength=target.num_joints)
    both = np.nonzero((n_src[src] > 1) & (n_tgt[tgt] > 1))[0]
    if both.size:
        k = int(both[0])
        s, t = int(src[k]), int(tgt[k])
        other_t = next(j for j in range(P) if src[j] == s and j != k)
        other_s = next(j for j in range(P) if tgt[j] == t and j != k)
        _fail(mapping, f"many-to-many: {_pair_label(mapping, k)}: source joint {mapping.pairs[k][0]!r} also "
                       f"drives {mapping.pairs[other_t][1]!r} ({_pair_label(mapping, other_t)}) and target joint "
                       f"{mapping.pairs[k][1]!r} is also driven by {mapping.pairs[other_s][0]!r} "
                       f"({_pair_label(mapping, other_s)}); a source joint may drive several target joints, or "
                       f"several source joints one target joint, not both in one group", k)
    # --- crossed ancestry, all pairs at once
    As = ancestor_matrix(source)[src[:, None], src[None, :]]  # (P, P): src p is ancestor of src q
    At = ancestor_matrix(target)[tgt[:, None], tgt[None, :]]
    crossed = As & At.T  # p anc q in source, but map(q) anc map(p) in target
    if crossed.any():
        p, q = (int(x) for x in np.argwhere(crossed)[0])
        k = max(p, q)
        (a, a2), (b, b2) = mapping.pairs[p], mapping.pairs[q]
        _fail(mapping, f"crossed ancestry: {_pair_label(mapping, p)} and {_pair_label(mapping, q)}: {a!r} is an "
                       f"ancestor of {b!r} in the source, but in the target their partners are the other way round "
                       f"({b2!r} is an ancestor of {a2!r})", k)
    # --- twist offsets
    twist = np.zeros(target.num_joints)
    mapped = np.zeros(target.num_joints, bool)
    mapped[tgt] = True
    for name, deg in mapping.twist.items():
        line = (mapping.twist_lines or {}).get(name)
        if name not in target.index:
            try:
                target.joint(name)
            except KeyError as e:
                raise MappingError(mapping.path or "<map>", f"twist: {e.args[0]} in the target skeleton", line) from None
        t = target.index[name]
        if not mapped[t]:
            raise MappingError(mapping.path or "<map>", f"twist for {name!r}, which is in no pair "
                                                        f"(only mapped joints are aligned)", line)
        if not np.isfinite(deg):
            raise MappingError(mapping.path or "<map>", f"twist for {name!r} is {deg}", line)
        twist[t] = np.radians(deg)
    # --- index arrays, pairs sorted by target joint so each target is one run
    order = np.lexsort((src, tgt))
    src_s, tgt_s = src[order], tgt[order]
    starts = np.concatenate([[0], np.nonzero(np.diff(tgt_s))[0] + 1]).astype(np.int64)
    run_id = np.cumsum(np.concatenate([[0], (np.diff(tgt_s) != 0).astype(np.int64)]))
    group_first = starts[run_id]
    tgt_src = np.full(target.num_joints, -1, np.int64)
    tgt_src[tgt_s[starts]] = src_s[starts]
    src_tgt = np.full(source.num_joints, target.num_joints, np.int64)
    np.minimum.at(src_tgt, src_s, tgt_s)  # each source joint's lowest target joint
    src_tgt[src_tgt == target.num_joints] = -1
    count = np.bincount(tgt_s, minlength=target.num_joints).astype(np.int64)
    scount = np.bincount(src_s, minlength=source.num_joints).astype(np.int64)
    arrays = dict(src_idx=src_s, tgt_idx=tgt_s, group_start=starts, group_first=group_first,
                  mapped_tgt=tgt_s[starts], tgt_src=tgt_src, src_tgt=src_tgt, tgt_count=count,
                  src_count=scount, twist=twist)
    for a in arrays.values():
        a.setflags(write=False)
    return BoundMapping(mapping, source, target, **arrays)


def bind_either_way(mapping: Mapping, skel_a: Skeleton, skel_b: Skeleton, flip: str = "skeletons"):
    """Bind ``mapping`` between skeletons A and B whichever way it was written
    (the one place a map is read the other way round).

    Returns ``(bound, a_side)``: ``a_side`` is ``"source"`` when the map binds
    as written (A is its source skeleton), ``"target"`` when only the other
    reading binds.  That reading depends on ``flip``:

    - ``"skeletons"`` (a morph, which has no direction): the map as written,
      with B as its source -- ``bound`` runs B -> A and keeps its twists;
    - ``"map"`` (retarget, which goes from A to B): ``mapping.reversed()``
      from A to B -- ``bound.mapping`` is the reversed map (twists dropped,
      :meth:`Mapping.reversed`).

    A map that fits neither way raises the :class:`MappingError` of the reading
    as written (its messages name the map's own lines).
    """
    if flip not in ("skeletons", "map"):
        raise ValueError(f"flip must be 'skeletons' or 'map', not {flip!r}")
    try:
        return bind_mapping(mapping, skel_a, skel_b), "source"
    except MappingError as first:
        try:
            if flip == "skeletons":
                return bind_mapping(mapping, skel_b, skel_a), "target"
            return bind_mapping(mapping.reversed(), skel_a, skel_b), "target"
        except MappingError:
            raise first from None
