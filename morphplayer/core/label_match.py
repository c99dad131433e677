"""Pair the joints of two labelled skeletons (:mod:`.body_labels`) into a valid map.

:func:`match_labels` pairs joints whose labels agree, side by side:

- one joint a side (a pelvis, a left thigh): the pair;
- chains (the spine, the neck, a tail, and any other label several joints
  share): an order-keeping alignment by place along the chain (arc length),
  a joint one rig has and the other not left out, names breaking ties;
- fingers and toes: the digit chains of one hand are matched by where each
  points from the hand (a frame turning with the hand; names as a cue), the
  knuckles of two matched digits in order from the hand (a digit base
  sitting on the hand only with its like).

The result is then made valid: pairs are kept in order of priority while they
cross no kept pair's ancestry, then each pair must hang from the same pair on
both sides (its nearest paired ancestor; IK effectors excepted), repaired by
dropping the pair whose loss leaves the fewest violations (lower-priority
labels first: a neck joint before a clavicle), which is what a rigger does
when one rig hangs its arms from the neck and the other from the chest.  For
the morph (``for_morph``) the meta-skeleton's own check runs too, both ways.

Legs onto a tail (the paper's shark on a man): when one body is legless
(:attr:`.body_structure.BodyStructure.legless`: a fish, a snake) and has a
midline tail chain, and the other has one pair of legs and no tail, each leg
chain (thigh, shin, foot) is paired with the tail past its root joint (the
hinge where it leaves the trunk, :func:`_tail_chain`) by place along it (arc
length), both legs with the same tail joints: one-to-many from the
tail's side, many-to-one from the legs'.  The repairs run on the left leg's
pairs; the right leg's twins join after them (they hang from the same pairs,
the legs being mirror images), so the rest of the map (fins onto arms, never
onto feet: fins are arm-labelled) is made as before.

Last (``one_to_many``), a source joint also takes the target's other joints
of its segment below the paired one (a second neck joint, metatarsals:
:mod:`.label_groups`).

Each pair gets a confidence (labels read off the limbs' structure are surer
than labels of a chain position; agreeing names raise it, disagreeing names
lower it) and a reason in words.  numpy (scipy for the digits' assignment).
"""
from __future__ import annotations

import numpy as np

from .body_labels import BodyLabels
from .label_groups import GROUP_CONFIDENCE as _CONF_GROUP
from .label_groups import group_pairs
from .naming import name_similarity

__all__ = ["match_labels"]

# Labels that are paired, with a priority (higher: kept first in repairs) and a base confidence.
_PAIRED = {
    "pelvis": (10, 0.9), "thigh": (9, 0.9), "shin": (9, 0.9), "foot": (8, 0.85), "upper_arm": (9, 0.9),
    "forearm": (9, 0.9), "hand": (8, 0.85), "head": (8, 0.85), "clavicle": (7, 0.8), "spine": (6, 0.75),
    "neck": (5, 0.7), "toe": (4, 0.7), "tail": (3, 0.65), "finger": (2, 0.6),
    "extra:hip": (1, 0.5), "extra:shoulder": (1, 0.5),
}


# Legs onto a legless body's tail: priority and base confidence (a chain place).
_LEGS_ON_TAIL = (3, 0.6)  # a tail pair: any labelled pair it conflicts with is kept first


def _tail_reason(sl, tl, a, b) -> str:
    leg_bl, j = (sl, a) if sl.label[a] != "tail" else (tl, b)
    sw = {1: "left ", -1: "right ", 0: ""}[int(leg_bl.side[j])]
    return f"{sw}{leg_bl.label[j]} onto the legless body's tail (both legs on one tail, position along the chain)"


def _confidence(structural: float, name_sim) -> float:
    """Structure and names as independent evidence: agreeing names raise the
    structural confidence (``1 - (1 - s)(1 - 0.9 sim)``), disagreeing names
    lower it by up to 30%; names that say nothing leave it."""
    if name_sim is None or name_sim == 0:
        return structural
    if name_sim > 0:
        return 1.0 - (1.0 - structural) * (1.0 - 0.9 * name_sim)
    return structural * (1.0 + 0.3 * name_sim)


def _groups(bl: BodyLabels):
    """``{(label, side): [joints]}`` of the paired labels."""
    out = {}
    for j, lab in enumerate(bl.label):
        if lab in _PAIRED:
            out.setdefault((lab, int(bl.side[j])), []).append(j)
    return out


def _monotone(C, gap):
    """Order-keeping match of two sorted lists (a sequence alignment): cost
    ``C[ia, ib]`` for a pair, ``gap`` for a joint left unmatched, so a
    lumbar joint one rig has and the other not stays out instead of pushing
    its neighbours along; ``[(ia, ib)]`` minimising the total."""
    m, n = C.shape
    D = np.zeros((m + 1, n + 1))
    D[:, 0] = gap * np.arange(m + 1)
    D[0, :] = gap * np.arange(n + 1)
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            D[i, j] = min(D[i - 1, j - 1] + C[i - 1, j - 1], D[i - 1, j] + gap, D[i, j - 1] + gap)
    out, i, j = [], m, n
    while i > 0 and j > 0:
        if np.isclose(D[i, j], D[i - 1, j - 1] + C[i - 1, j - 1]):
            out.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif np.isclose(D[i, j], D[i - 1, j] + gap):
            i -= 1
        else:
            j -= 1
    out.reverse()
    return out


def _chain_cost(sl, tl, S, T, ks, kt):
    """Cost of pairing chain joints: distance along the chain, less a bonus
    where the names say the same (CMU's Spine1 meets Mixamo's Spine1)."""
    ns = [sl.names[j] for j in S]
    nt = [tl.names[j] for j in T]
    C = np.abs(np.subtract.outer(np.asarray(ks, float), np.asarray(kt, float)))
    for a in range(len(S)):
        for b in range(len(T)):
            sim = name_similarity(ns[a], nt[b])
            if sim is not None and ns[a].raw.lower() == nt[b].raw.lower():
                C[a, b] -= 0.5
            elif sim is not None and sim >= 0.99 and ns[a].numbers == nt[b].numbers:
                C[a, b] -= 0.3
    return C


def _finger_chains(bl: BodyLabels, joints):
    """Digit joints of one hand (or foot) as chains, ordered across it.

    The digit forest is cut into root-to-tip chains: where a digit branches
    (Kinect's thumb hangs from its hand joint), the branch reaching farthest
    goes on and the others start chains of their own."""
    skel = bl.skeleton
    st = bl.structure
    jset = set(joints)
    reach = {}
    for j in sorted(joints, key=lambda k: -skel.depth[k]):
        reach[j] = max([float(np.linalg.norm(st.P[c] - st.P[j])) + reach[c]
                        for c in st.children[j] if c in jset] + [0.0])
    chains = []
    starts = [j for j in joints if skel.parents[j] not in jset]
    while starts:
        j = starts.pop(0)
        ch = [j]
        while True:
            kids = sorted((c for c in st.children[ch[-1]] if c in jset),
                          key=lambda c: -(float(np.linalg.norm(st.P[c] - st.P[ch[-1]])) + reach[c]))
            if not kids:
                break
            ch.append(kids[0])
            starts.extend(kids[1:])
        chains.append(ch)
    # Across the hand: along the body's forward axis (a T-pose or an A-pose hand
    # spreads its fingers front to back; the thumb is in front).
    chains.sort(key=lambda ch: -float(st.P[ch[0]] @ st.forward))
    return chains


def _split_base(bl: BodyLabels, chain):
    """``(base or None, rest)``: a chain's first joint when it sits on the hand."""
    st = bl.structure
    p = st.parents[chain[0]]
    if p >= 0 and np.linalg.norm(st.P[chain[0]] - st.P[p]) < 1e-3 * st.size and bl.label[p] in ("hand", "foot"):
        return chain[0], chain[1:]
    return None, list(chain)


def _finger_feature(bl: BodyLabels, ch):
    """Where a finger chain points from the hand, in a frame turning with the
    hand (its incoming bone; the body's forward; their cross, mirrored on the
    right), so a T-pose hand and an A-pose hand compare alike."""
    st = bl.structure
    P = st.P
    par = st.parents
    hand = par[ch[0]]
    while hand >= 0 and bl.label[hand] == "finger":
        hand = par[hand]
    if hand < 0 or par[hand] < 0:
        return np.zeros(3)
    e1 = P[hand] - P[par[hand]]
    n1 = np.linalg.norm(e1)
    if n1 < 1e-12:
        return np.zeros(3)
    e1 = e1 / n1
    e2 = st.forward - (st.forward @ e1) * e1
    e2 = e2 / max(np.linalg.norm(e2), 1e-12)
    e3 = np.cross(e1, e2) * (bl.side[ch[0]] or 1)
    v = P[ch[-1]] - P[hand]
    if st.has_tip[ch[-1]]:
        v = st.tip[ch[-1]] - P[hand]
    v = np.array([v @ e1, v @ e2, v @ e3])
    return v / max(np.linalg.norm(v), 1e-12)


def _match_fingers(sl, tl, cs, ct):
    """Finger chains of two hands paired by where they point (and, as a cue,
    by their names: which finger a name says); ``[(ia, ib)]``."""
    from scipy.optimize import linear_sum_assignment
    fs = [_finger_feature(sl, c) for c in cs]
    ft = [_finger_feature(tl, c) for c in ct]
    ns = [sl.names[c[0]] for c in cs]
    nt = [tl.names[c[0]] for c in ct]
    C = np.zeros((len(cs), len(ct)))
    for a in range(len(cs)):
        for b in range(len(ct)):
            sim = name_similarity(ns[a], nt[b])
            C[a, b] = -float(fs[a] @ ft[b]) - 1.5 * (sim if sim is not None else 0.0)
    r, c = linear_sum_assignment(C)
    return sorted(zip(r.tolist(), c.tolist()))


def _pairs_for_group(sl: BodyLabels, tl: BodyLabels, lab, S, T):
    if len(S) == 1 and len(T) == 1:
        return [(S[0], T[0])]
    if lab in ("finger", "toe"):  # digits: chains matched by where they point, knuckles in order
        cs, ct = _finger_chains(sl, S), _finger_chains(tl, T)
        out = []
        for a, b in _match_fingers(sl, tl, cs, ct):
            # A digit joint on the hand itself (CMU's LeftFingerBase at the
            # wrist) meets only its like; the knuckles after it pair in order
            # from the hand out (rigs differ in the markers they put at tips).
            (ba, ra), (bb, rb) = _split_base(sl, cs[a]), _split_base(tl, ct[b])
            if ba is not None and bb is not None:
                out.append((ba, bb))
            out += list(zip(ra, rb))
        return out
    # A chain: order along it (then depth), matched in order by position.
    S = sorted(S, key=lambda j: (sl.order[j], sl.skeleton.depth[j]))
    T = sorted(T, key=lambda j: (tl.order[j], tl.skeleton.depth[j]))
    ks = [float(sl.order[j]) for j in S]
    kt = [float(tl.order[j]) for j in T]
    if lab in ("hand", "foot", "head", "pelvis"):
        # Several joints with one such label (parallel palm bones): the one
        # with the most below it stands for the group.
        S = [max(S, key=lambda j: len(sl.structure.subtree(j)))]
        T = [max(T, key=lambda j: len(tl.structure.subtree(j)))]
        return [(S[0], T[0])]
    if lab == "neck":
        # Both first neck joints start the neck where it leaves the chest,
        # wherever the rigs put their chest joint (CMU's Neck sits on Spine1,
        # at place 0; a Mixamo Neck halfway up): paired, so that the target's
        # further neck joints lie below a paired one (label_groups); the rest by place.
        rest = _monotone(_chain_cost(sl, tl, S[1:], T[1:], ks[1:], kt[1:]), gap=0.2) if len(S) > 1 < len(T) else []
        return [(S[0], T[0])] + [(S[1 + a], T[1 + b]) for a, b in rest]
    return [(S[a], T[b]) for a, b in _monotone(_chain_cost(sl, tl, S, T, ks, kt), gap=0.2)]


def _nearest_paired(par, paired_mask):
    """``(J,)`` nearest strict ancestor that is paired, or -1 (root to leaf)."""
    J = len(par)
    out = np.full(J, -1)
    for j in range(1, J):
        p = par[j]
        out[j] = p if paired_mask[p] else out[p]
    return out


def _uncross(pairs, prio, conf, anc_s, anc_t):
    """The pairs kept when they are taken in order of priority (then
    confidence) and each is kept only if it shares no joint with, and crosses
    the ancestry of, none kept before; ``(pairs, prio)``.  O(P^2) in all."""
    order = sorted(range(len(pairs)), key=lambda i: (-prio[i], -conf[i], i))
    src, tgt, kept = [], [], []
    for i in order:
        a, b = pairs[i]
        if src:
            S, T = np.array(src), np.array(tgt)
            clash = (S == a) | (T == b) | (anc_s[a, S] & anc_t[T, b]) | (anc_s[S, a] & anc_t[b, T])
            if clash.any():
                continue
        src.append(a)
        tgt.append(b)
        kept.append(i)
    kept.sort()
    return [pairs[i] for i in kept], [prio[i] for i in kept]


def _violations(pairs, ps, pt, loose=frozenset()):
    """``[(i, qa, qb)]``: pairs ``i`` whose nearest paired ancestors differ on
    the two sides (``qa``, ``qb``: those pairs' indices, -1 for none).  Pairs
    with a joint in ``loose`` (``(side, joint)``: IK effectors outside their
    limb's chain) are exempt.  O(P + J)."""
    if not pairs:
        return []
    src = np.array([a for a, _ in pairs])
    tgt = np.array([b for _, b in pairs])
    ms = np.zeros(len(ps), bool)
    mt = np.zeros(len(pt), bool)
    ms[src] = True
    mt[tgt] = True
    ns, nt = _nearest_paired(ps, ms), _nearest_paired(pt, mt)
    of_s = {a: i for i, a in enumerate(src.tolist())}
    of_t = {b: i for i, b in enumerate(tgt.tolist())}
    bad = []
    for i, (a, b) in enumerate(pairs):
        if ("s", a) in loose or ("t", b) in loose:
            continue
        qa = of_s.get(int(ns[a]), -1) if ns[a] >= 0 else -1
        qb = of_t.get(int(nt[b]), -1) if nt[b] >= 0 else -1
        if qa != qb:
            bad.append((i, qa, qb))
    return bad


def _repair(pairs, prio, ps, pt, loose=frozenset()):
    """Drop pairs (crossing-free already) until each hangs from the same pair
    on both sides (IK effectors in ``loose`` excepted): of the pairs in a
    violation, the one of lowest priority whose loss leaves the fewest."""
    pairs = list(pairs)
    prio = list(prio)
    for _ in range(len(pairs) + 1):
        bad = _violations(pairs, ps, pt, loose)
        if not bad:
            break
        i, qa, qb = bad[0]
        cands = [c for c in {i, qa, qb} if c >= 0]
        best, best_key = None, None
        for c in sorted(cands):
            trial = pairs[:c] + pairs[c + 1:]
            key = (prio[c], len(_violations(trial, ps, pt, loose)))
            if best_key is None or key < best_key:
                best, best_key = c, key
        del pairs[best]
        del prio[best]
    return pairs, prio


def _morph_valid(pairs, prio, A, B, twin_of=None, with_roots=False):
    """Drop pairs until the morph's meta-skeleton can be built both ways
    (A into B and back: :func:`.meta_skeleton.meta_conflict`; an IK foot
    outside its leg's chain, a control root above pairs that the other rig
    nests differently): of the pairs a conflict names, the one of lowest
    priority, then the deeper in both rigs (every other pair when it names
    none).  ``twin_of``: ``{pair: its twin}`` (legs onto a tail: a pair and
    the other leg's), dropped together so one leg never follows the tail
    alone.  ``with_roots``: checked with the two roots paired where neither
    is (as :func:`.morph_pairs.morph_mapping` pairs them).  Returns
    ``(pairs, builds)``."""
    from .meta_skeleton import meta_conflict
    pairs, prio = list(pairs), list(prio)
    twin_of = twin_of or {}
    for _ in range(len(pairs) + 1):
        # Both ways each round, so the map and its reverse lose the same pairs.
        if not pairs:
            break
        roots = [(0, 0)] if with_roots and all(a != 0 and b != 0 for a, b in pairs) else []
        there = meta_conflict(A, B, pairs + roots)
        back = meta_conflict(B, A, [(b, a) for a, b in pairs + roots])
        if there is None and back is None:
            return pairs + roots, True
        named = set((there or ("", ()))[1]) | {(a, b) for b, a in (back or ("", ()))[1]}
        involved = [i for i, pq in enumerate(pairs) if pq in named] or list(range(len(pairs)))
        k = min(involved, key=lambda i: (prio[i], -(A.depth[pairs[i][0]] + B.depth[pairs[i][1]]),
                                         tuple(sorted((A.names[pairs[i][0]], B.names[pairs[i][1]])))))
        gone = {pairs[k], twin_of.get(pairs[k])}
        keep = [i for i, pq in enumerate(pairs) if pq not in gone]
        pairs, prio = [pairs[i] for i in keep], [prio[i] for i in keep]
    return pairs, False


def _chain_place(st, chain):
    """Where each joint of ``chain`` (root-first) sits along it in ``[0, 1)``:
    arc length from its first joint, over the chain's length to its last
    joint's tip (its own bone counted, so a one-joint chain is ``[0]``)."""
    P = st.P
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P[chain], axis=0), axis=1))])
    last = chain[-1]
    tail = float(np.linalg.norm(st.tip[last] - P[last])) if st.has_tip[last] else 0.0
    total = float(arc[-1]) + tail
    return arc / total if total > 1e-12 else np.zeros(len(chain))


def _leg_chains(bl: BodyLabels):
    """``{side: [thigh, shin, foot]}`` of a body with one pair of legs and no
    tail (the joints it has of those, root-first), else None."""
    if bl.structure.legless or "tail" in bl.label:
        return None
    out = {}
    for side in (1, -1):
        chain = []
        for lab in ("thigh", "shin", "foot"):
            js = [j for j, (lb, sd) in enumerate(zip(bl.label, bl.side)) if lb == lab and sd == side]
            if lab == "thigh" and len(js) != 1:
                return None  # no legs, or more than one pair (a spider): not a pair of legs
            if js:
                chain.append(max(js, key=lambda j: len(bl.structure.subtree(j))))
        out[side] = chain
    return out


def _tail_chain(bl: BodyLabels):
    """The part of a legless body's midline tail (a fish, a snake) that legs
    follow, root-first, else None: the tail past its root joint.  The root
    joint is the hinge where the tail leaves the trunk, turning the whole tail
    as a pelvis turns both legs (and a pelvis is no leg); the joints after it
    are the tail proper, the fin the paper's legs follow."""
    if not bl.structure.legless:
        return None
    tail = [j for j, (lb, sd) in enumerate(zip(bl.label, bl.side)) if lb == "tail" and sd == 0]
    if len(tail) < 2 or set(tail) & set(bl.effectors):
        return None  # one joint (an IK pole beside a coiled snake) or IK targets: not a chain to bend
    anc = bl.skeleton.ancestors()
    tail.sort(key=lambda j: bl.skeleton.depth[j])
    if any(not anc[a, b] for a, b in zip(tail, tail[1:])):
        return None  # a branching tail: no one chain for the legs to follow
    return tail[1:]


def _legs_onto_tail(sl: BodyLabels, tl: BodyLabels):
    """``(pairs, twins)``: the left leg's pairs with the tail (as ``(source,
    target)``), and ``{pair: right leg's pair}`` (module doc), or empty."""
    for legs_bl, tail_bl, legs_are_source in ((sl, tl, True), (tl, sl, False)):
        legs, tail = _leg_chains(legs_bl), _tail_chain(tail_bl)
        if legs is None or tail is None:
            continue
        kt = _chain_place(tail_bl.structure, tail)
        per_side = {}
        for side, chain in legs.items():
            kl = _chain_place(legs_bl.structure, chain)
            C = np.abs(np.subtract.outer(kl, kt))
            per_side[side] = [(chain[i], tail[k]) for i, k in _monotone(C, gap=0.2)]
        flip = (lambda p: p) if legs_are_source else (lambda p: (p[1], p[0]))
        right = {k: j for j, k in per_side[-1]}  # tail joint -> right leg joint
        left = [flip(p) for p in per_side[1]]
        twins = {flip((j, k)): flip((right[k], k)) for j, k in per_side[1] if k in right}
        return left, twins
    return [], {}


def match_labels(sl: BodyLabels, tl: BodyLabels, for_morph: bool = False, min_confidence: float = 0.0,
                 one_to_many: bool = True):
    """``[(source joint, target joint, confidence, reason)]`` sorted by source
    joint: a valid map between two labelled skeletons (module doc), one-to-one
    but for a legless body's tail on both legs of the other.

    ``for_morph``: also a map the morph's meta-skeleton accepts, both ways
    (pairs nest the same way in both rigs with no exception: a game rig's IK
    feet, which retargeting places at its legs' ends, stay unpaired).
    ``min_confidence``: pairs below it are left out before the repairs, so
    the map is valid as returned.  ``one_to_many``: then a source joint also
    takes the target's other joints of its segment (a second neck joint,
    metatarsals: :func:`.label_groups.group_pairs`)."""
    gs, gt = _groups(sl), _groups(tl)
    pairs, prio, conf, why = [], [], [], []
    twins_info = {}
    ns, nt = sl.names, tl.names
    for key in sorted(set(gs) & set(gt), key=lambda k: -_PAIRED[k[0]][0]):
        lab, side = key
        for a, b in _pairs_for_group(sl, tl, lab, gs[key], gt[key]):
            p, base = _PAIRED[lab]
            sim = name_similarity(ns[a], nt[b])
            c = _confidence(base, sim)
            pairs.append((a, b))
            prio.append(p)
            conf.append(float(np.clip(c, 0.0, 1.0)))
            sw = {1: "left ", -1: "right ", 0: ""}[side]
            how = ("structure" if lab in ("pelvis", "head", "thigh", "shin", "foot", "upper_arm", "forearm",
                                          "hand", "clavicle")
                   else "where the digit points, knuckles in order" if lab in ("finger", "toe")
                   else "helper at the same place" if lab.startswith("extra:")
                   else "position along the chain")
            names_say = "" if sim is None else ("; names agree" if sim >= 0.5 else
                                                ("; names differ" if sim < 0 else ""))
            what = lab.split(":")[-1] + " helper" if lab.startswith("extra:") else lab.replace("_", " ")
            why.append(f"{sw}{what} on both ({how}){names_say}")
    tail_pairs, twins = _legs_onto_tail(sl, tl)
    for a, b in tail_pairs:
        c = _confidence(_LEGS_ON_TAIL[1], None)
        pairs.append((a, b))
        prio.append(_LEGS_ON_TAIL[0])
        conf.append(c)
        why.append(_tail_reason(sl, tl, a, b))
    for (a, b) in twins.values():
        pairs_twin_info = (_confidence(_LEGS_ON_TAIL[1], None), _tail_reason(sl, tl, a, b))
        twins_info[(a, b)] = pairs_twin_info
    info = {pq: (c, w) for pq, c, w in zip(pairs, conf, why)}
    info.update(twins_info)
    keep = [i for i, c in enumerate(conf) if c >= min_confidence]
    pairs, prio, conf = [pairs[i] for i in keep], [prio[i] for i in keep], [conf[i] for i in keep]
    ps, pt = np.asarray(sl.skeleton.parents), np.asarray(tl.skeleton.parents)
    loose = frozenset([("s", j) for j in sl.effectors] + [("t", j) for j in tl.effectors])
    kept, kept_prio = _uncross(pairs, prio, conf, sl.skeleton.ancestors(), tl.skeleton.ancestors())
    kept, kept_prio = _repair(kept, kept_prio, ps, pt, loose)
    extra = [pq for pq in _extend_by_names(sl, tl, kept, ns, nt, info) if info[pq][0] >= min_confidence]
    if extra:  # (checked again: a helper both rigs name alike may nest differently below)
        kept, kept_prio = _repair(kept + extra, kept_prio + [0] * len(extra), ps, pt, loose)
    # The right leg's twins of the left leg's pairs that were kept (module doc).
    got = [(twins[pq], p) for pq, p in zip(kept, kept_prio) if pq in twins and info[twins[pq]][0] >= min_confidence]
    kept, kept_prio = kept + [t for t, _ in got], kept_prio + [p for _, p in got]
    if for_morph:
        twin_of = {**{p: q for p, q in twins.items()}, **{q: p for p, q in twins.items()}}
        mprio = kept_prio
        mv, builds = _morph_valid(kept, mprio, sl.skeleton, tl.skeleton, twin_of)
        if not builds:
            # No map builds with the roots apart (two bodies each hanging from
            # its own unpaired root, a fish's): pair the roots, as the morph would.
            mv2, builds = _morph_valid(kept, mprio, sl.skeleton, tl.skeleton, twin_of, with_roots=True)
            if builds:
                mv = mv2
                info.setdefault((0, 0), (0.5, "the two roots, the morph's common top (neither is paired)"))
        kept = mv
    if one_to_many and _CONF_GROUP >= min_confidence:
        for a, b, c, w in group_pairs(sl, tl, kept, for_morph):
            info[(a, b)] = (c, w)
            kept = kept + [(a, b)]
    return sorted(((a, b, info[(a, b)][0], info[(a, b)][1]) for a, b in kept), key=lambda x: x[0])


def _extend_by_names(sl, tl, kept, ns, nt, info):
    """Joints left unpaired whose parents are paired to each other and whose
    names are the same (a helper both rigs share, like CMU's LeftFingerBase):
    paired too, root to leaf.  Such a pair hangs from the same pair on both
    sides; pairs below it may not, so the caller checks the map again."""
    ps, pt = sl.skeleton.parents, tl.skeleton.parents
    s2t = {a: b for a, b in kept}
    used_t = {b for _, b in kept}
    kids_t = {}
    for k in range(1, len(pt)):
        kids_t.setdefault(int(pt[k]), []).append(k)
    out = []
    for a in range(1, len(ps)):
        if a in s2t or int(ps[a]) not in s2t:
            continue
        for b in kids_t.get(s2t[int(ps[a])], []):
            if b not in used_t and ns[a].raw.lower() == nt[b].raw.lower():
                s2t[a] = b
                used_t.add(b)
                out.append((a, b))
                info[(a, b)] = (_confidence(0.5, 1.0), "same name, under paired parents")
                break
    return out
