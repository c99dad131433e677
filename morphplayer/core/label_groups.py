"""One-to-many pairs inside one body segment: a source joint on the several
target joints that segment has (a second and third neck joint, spine
segments, metatarsals under the foot), after :func:`.label_match.match_labels`.

A one-to-one map leaves such joints unpaired: the target's neck has three
joints, the source's one.  :func:`group_pairs` adds, for an unpaired target
joint ``t`` whose label (with side) is a segment label, the pair ``(a, t)``
when ``t``'s nearest paired ancestor ``b`` has ``t``'s label, and so has
every joint between (``neck01 -> neck02 -> neck03``, a foot -> its
metatarsals), ``a`` being ``b``'s one source joint, of that label too; or, for a fan
(palm bones out of one forearm end), when a sibling starting at ``t``'s
place has ``t``'s label and is paired so.
Found by structure only (the chain, and the labels :mod:`.body_labels` reads
from geometry and topology); ``t`` lies on the bone that ``a`` drives.

A joint *above* the paired one of its segment (CMU's ``Neck`` above the
paired ``Neck1``) is left unpaired: it lies on the source's bone before, and
joining the joint after would turn the bone above it with the wrong source
(the head moved by 8% of the figure's size on a measured pair); the
composite bone (:mod:`.composite`) keeps it.  Twist joints (a split bone:
``twist``), helpers, digits and tails are left alone (SEGMENT_LABELS),
and so are legless bodies (a snake's trunk has no arm roots to split its
spine from its neck: its labels there are a guess).

Transfer (:mod:`.retarget`): each target of a group follows its source's
world rotation change from its own aligned rest, so a group turns as one
rigid piece with its source bone (the joints after the first keep their
aligned-rest local rotations; a twist split among them stays on the first).

The map stays valid: a pair hangs, on the target side, from a joint its own
source drives or from the pair its source hangs from (:func:`group_violations`),
with no crossed ancestry; an added pair that breaks this, or that the
meta-skeleton blames (:func:`.meta_skeleton.meta_conflict`, both ways; where
the map built the morph before, and always with ``for_morph``), is left out.
Source joints of a many-to-one group (legs onto a tail) take no more
targets (many-to-many is refused by binding).  numpy only.
"""
from __future__ import annotations

import numpy as np

from .body_labels import BodyLabels

__all__ = ["group_pairs", "group_violations", "SEGMENT_LABELS", "GROUP_CONFIDENCE"]

# Labels whose extra joints join a group: the core body segments (not
# twists, helpers, digits or tails: a twist is labelled apart, digits and
# tails are chains matched joint by joint already).  The hand too: the
# metacarpals under a wrist (MakeHuman's), or the palm bones a forearm with
# no wrist joint fans into (a mech's: :func:`_fan_sibling`); fan bones that
# are fingers (MHX's ``__Index1`` past a palm-long wrist bone, an
# astronaut's knuckles at the wrist) are labelled finger by :mod:`.hand_fans`.
SEGMENT_LABELS = frozenset({"pelvis", "spine", "neck", "head", "clavicle", "upper_arm", "forearm",
                            "hand", "thigh", "shin", "foot"})
GROUP_CONFIDENCE = 0.6  # a chain place in a segment, below the segment's own pair


def _full(bl: BodyLabels, j: int):
    lab = bl.label[j]
    return (lab, int(bl.side[j])) if lab in SEGMENT_LABELS else None


def _nearest_paired(par, paired, j):
    p = int(par[j])
    while p >= 0 and p not in paired:
        p = int(par[p])
    return p


def group_violations(pairs, ps, pt, loose=frozenset()):
    """``[(source, target)]`` of ``pairs`` that hang badly, groups allowed.

    A pair ``(a, b)`` is fine when ``b``'s nearest paired target ancestor
    ``b'`` is driven by ``a`` itself (a group member below its group's
    first) or by ``a``'s nearest paired source ancestor (or neither has one).
    Pairs with a joint in ``loose`` (``("s", j)``/``("t", j)``: IK
    effectors) are exempt.  ``ps``/``pt``: parent arrays.  O(P depth)."""
    src_of = {}
    for a, b in pairs:
        src_of.setdefault(b, set()).add(a)
    paired_s = {a for a, _ in pairs}
    bad = []
    for a, b in pairs:
        if ("s", a) in loose or ("t", b) in loose:
            continue
        qs = _nearest_paired(ps, paired_s, a)
        qt = _nearest_paired(pt, src_of, b)
        if qt < 0:
            ok = qs < 0
        else:
            ok = a in src_of[qt] or qs in src_of[qt]
        if not ok:
            bad.append((a, b))
    return bad


def _crossed(pairs, anc_s, anc_t, new):
    """The pairs of ``new`` whose ancestry crosses a pair of ``pairs``."""
    if not pairs:
        return set()
    S = np.array([a for a, _ in pairs])
    T = np.array([b for _, b in pairs])
    out = set()
    for a, t in new:
        if (anc_s[a, S] & anc_t[T, t]).any() or (anc_s[S, a] & anc_t[t, T]).any():
            out.add((a, t))
    return out


def _candidates(sl: BodyLabels, tl: BodyLabels, kept):
    """``[(a, t)]`` proposed for the unpaired target segment joints (module doc)."""
    pt = tl.skeleton.parents
    src_of = {}
    for a, b in kept:
        src_of.setdefault(b, []).append(a)
    # A source joint may take more targets only when each of its targets has it
    # alone (one-to-many, never many-to-many) and its label is the segment's.
    def source_for(b, lab):
        srcs = src_of.get(b, [])
        if len(srcs) != 1 or _full(sl, srcs[0]) != lab:
            return None
        a = srcs[0]
        if any(len(src_of[bb]) > 1 for aa, bb in kept if aa == a):
            return None
        return a

    out = []
    # Root to leaf, so a joint below one just added sees it (neck02 -> neck03).
    for t in sorted(range(tl.skeleton.num_joints), key=lambda j: tl.skeleton.depth[j]):
        lab = _full(tl, t)
        if t in src_of or lab is None or t in tl.effectors:
            continue
        # up through unpaired joints of the label to a paired one of it
        p = int(pt[t])
        while p >= 0 and p not in src_of and _full(tl, p) == lab:
            p = int(pt[p])
        if not (p >= 0 and p in src_of and _full(tl, p) == lab):
            p = _fan_sibling(tl, t, lab, src_of)
        if p >= 0:
            a = source_for(p, lab)
            if a is not None:
                out.append((a, t))
                src_of[t] = [a]
    return out


def _fan_sibling(tl: BodyLabels, t, lab, src_of) -> int:
    """A paired sibling of ``t`` of its label starting where ``t`` starts (a
    fan of palm bones out of a forearm with no wrist joint: the other bones
    of the paired one's segment), or -1."""
    p = int(tl.skeleton.parents[t])
    if p < 0:
        return -1
    P = tl.structure.P
    tol = 1e-3 * tl.structure.size
    for s in tl.structure.children[p]:
        if s != t and s in src_of and _full(tl, s) == lab and np.linalg.norm(P[s] - P[t]) < tol:
            return s
    return -1


def group_pairs(sl: BodyLabels, tl: BodyLabels, kept, for_morph: bool = False):
    """``[(source joint, target joint, confidence, reason)]``: the one-to-many
    pairs to add to the valid map ``kept`` (``[(a, b)]`` index pairs; module
    doc).  The map ``kept`` plus these is valid as ``kept`` was, and builds
    the morph both ways where ``kept`` did (``for_morph``: it does)."""
    if sl.structure.legless or tl.structure.legless:
        return []  # a fish's or snake's trunk has no arm roots to split spine from neck: no segments
    cand = _candidates(sl, tl, kept)
    if not cand:
        return []
    ps, pt = np.asarray(sl.skeleton.parents), np.asarray(tl.skeleton.parents)
    loose = frozenset([("s", j) for j in sl.effectors] + [("t", j) for j in tl.effectors])
    before = set(group_violations(kept, ps, pt, loose))
    crossed = _crossed(kept, sl.skeleton.ancestors(), tl.skeleton.ancestors(), cand)
    extra = [pq for pq in cand if pq not in crossed]
    for _ in range(len(extra) + 1):
        bad = [v for v in group_violations(kept + extra, ps, pt, loose) if v not in before]
        if not bad:
            break
        blamed = [v for v in bad if v in cand]
        if not blamed:  # an old pair now hangs from an added joint: drop that one
            src_of = {}
            for a, b in kept + extra:
                src_of.setdefault(b, set()).add(a)
            b = bad[0][1]
            q = _nearest_paired(pt, src_of, b)
            blamed = [pq for pq in extra if pq[1] == q] or extra[:1]
        extra = [pq for pq in extra if pq != blamed[0]]
    from .meta_skeleton import meta_conflict
    A, B = sl.skeleton, tl.skeleton
    # A map that builds the morph (every --for-morph map; most default ones)
    # keeps building it: the added pairs the meta-skeleton blames go.
    builds = for_morph or (meta_conflict(A, B, kept) is None
                           and meta_conflict(B, A, [(b, a) for a, b in kept]) is None)
    if builds and extra:
        for _ in range(len(extra) + 1):
            allp = kept + extra
            there = meta_conflict(A, B, allp)
            back = meta_conflict(B, A, [(b, a) for a, b in allp])
            if there is None and back is None:
                break
            named = set((there or ("", ()))[1]) | {(a, b) for b, a in (back or ("", ()))[1]}
            # the deepest added pair the conflict names, else the deepest added
            pool = [pq for pq in extra if pq in named] or extra
            drop = max(pool, key=lambda pq: (B.depth[pq[1]], pq[1]))
            extra = [pq for pq in extra if pq != drop]
    out = []
    for a, t in extra:
        lab, side = _full(tl, t)
        sw = {1: "left ", -1: "right ", 0: ""}[side]
        what = lab.replace("_", " ")
        out.append((a, t, GROUP_CONFIDENCE,
                    f"{sw}{what}: one source joint on the target's several {what} joints "
                    "(one-to-many, below the paired one in the segment)"))
    return out
