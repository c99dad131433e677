"""Pairing the joints of one label on two skeletons (:mod:`.label_match`'s step per label).

:func:`pairs_for_group` pairs the joints that share a label and a side on a
source and a target skeleton (:class:`.body_labels.BodyLabels`):

- one joint each: the pair;
- chains (the spine, a tail, any label several joints share): an
  order-keeping alignment (:func:`monotone`) by place along the chain (the
  labels' ``order``: arc length), a joint one rig has and the other not left
  out, names breaking ties; the neck pairs its first joints first (both start
  the neck);
- fingers and toes: the digit chains of one hand are matched by where each
  points from the hand (a frame turning with the hand; names as a cue), the
  knuckles of two matched digits in order from the hand (a digit base
  sitting on the hand only with its like);
- hands, feet, heads, pelvises with several joints (parallel palm bones):
  the one with the most below it stands for the group.

Indices are joint indices of each skeleton.  numpy (scipy for the digits' assignment).
"""
from __future__ import annotations

import numpy as np

from .body_labels import BodyLabels
from .naming import name_similarity

__all__ = ["pairs_for_group", "monotone"]


def monotone(C, gap):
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


def pairs_for_group(sl: BodyLabels, tl: BodyLabels, lab, S, T):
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
        rest = monotone(_chain_cost(sl, tl, S[1:], T[1:], ks[1:], kt[1:]), gap=0.2) if len(S) > 1 < len(T) else []
        return [(S[0], T[0])] + [(S[1 + a], T[1 + b]) for a, b in rest]
    return [(S[a], T[b]) for a, b in monotone(_chain_cost(sl, tl, S, T, ks, kt), gap=0.2)]
