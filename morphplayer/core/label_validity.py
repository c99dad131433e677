"""Making a map of joint pairs valid (:mod:`.label_match`'s repairs).

A map is valid when no two pairs cross (one pair's source an ancestor of the
other's while the targets are the other way round) and each pair hangs from
the same pair on both sides (its nearest paired ancestor; IK effectors
excepted).  :func:`uncross` keeps pairs in order of priority while they
cross no kept pair; :func:`repair` then drops, of the pairs in a violation,
the one of lowest priority whose loss leaves the fewest violations (a neck
joint before a clavicle: what a rigger does when one rig hangs its arms from
the neck and the other from the chest); :func:`morph_valid` drops pairs
until the morph's meta-skeleton builds both ways.

Pairs are ``(source joint, target joint)`` index pairs; ``prio`` their
priorities (higher kept first).  numpy only.
"""
from __future__ import annotations

import numpy as np

__all__ = ["uncross", "repair", "morph_valid"]


def _nearest_paired(par, paired_mask):
    """``(J,)`` nearest strict ancestor that is paired, or -1 (root to leaf)."""
    J = len(par)
    out = np.full(J, -1)
    for j in range(1, J):
        p = par[j]
        out[j] = p if paired_mask[p] else out[p]
    return out


def uncross(pairs, prio, conf, anc_s, anc_t):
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


def repair(pairs, prio, ps, pt, loose=frozenset()):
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


def morph_valid(pairs, prio, A, B, twin_of=None, with_roots=False):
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
