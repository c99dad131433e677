"""Automatic bone-correspondence suggestion (goes past paper 3.1, which leaves it to the user).

``suggest_mapping(src, tgt)`` proposes one-to-one pairs ``(source joint,
target joint)`` with a confidence in ``[0, 1]`` and a short reason; joints
without a good partner (a fox's tail, a man's fingers on a fox) stay unmapped.

How (each step works without names; names sharpen it):

1. **Anatomy of each skeleton** (:func:`.anatomy.analyze`): symmetry, left/right
   limbs, hind/fore parts, midline sections, and coordinates along each part
   in the body's own frame (see :mod:`.anatomy`).
2. **Scores** for every pair allowed by side and part (a limb's main chain
   and its branches count as one part): the structural fit (position along
   the part; for fingers and twist bones also the offset from where they
   hang, in a frame turning with the limb), *scaled* by name agreement
   (weighted by how unique the name's concept is in the skeleton:
   ``Spine``/``Spine1``/``Spine2`` all say "spine" and so weigh little) and
   by bone-direction agreement (weighted by how alike the two parts are
   posed: a man's arm and a dog's foreleg point differently, so geometry is
   not trusted there).  Scaling, not adding, means a name never pulls a joint
   to a place its part does not fit (Kinect's ``ShoulderLeft`` is an upper
   arm, Fox's ``LeftLeg01`` a thigh).
3. **Assignment**: the score matrix splits into independent blocks (one per
   part and side), each solved by ``scipy.optimize.linear_sum_assignment``;
   crossed ancestry (``a`` ancestor of ``b`` in the source but ``map(b)`` an
   ancestor of ``map(a)``), and, along the midline and between fingers,
   ancestry not kept both ways, is removed by branch and bound: forbid one or
   the other pair of a conflict, re-solve, keep the best conflict-free total.
4. **Confidence** combines the cues (structure alone stays below ~0.75;
   agreeing names and geometry raise it), is lowered by disagreeing cues and
   by a small *regret* (how much total score is lost if the pair is
   forbidden: co-located joints make it small), and is capped where the
   structural fit is poor.

The result is a valid mapping: one-to-one, no crossed ancestry.  numpy/scipy
only.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .anatomy import Anatomy, analyze
from .naming import name_similarity
from .skeleton import Skeleton

__all__ = ["SuggestedPair", "suggest_mapping", "suggestion_json"]

@dataclass(frozen=True)
class SuggestedPair:
    """One suggested correspondence: joint names, confidence in ``[0, 1]``, why."""
    source: str
    target: str
    confidence: float
    reason: str


# ---------------------------------------------------------------- scoring
_SIGMA = {"axial": 0.2, "tail": 0.2, "hind": 0.15, "fore": 0.15, "minor": 0.2}
W_NAME = 0.7
W_GEO = 0.4


def _concept_counts(an: Anatomy):
    cnt = {}
    for j, nm in enumerate(an.names):
        key = (nm.concept or nm.compact, int(an.side[j]))
        cnt[key] = cnt.get(key, 0) + 1
    return cnt


def _part_trust(a: Anatomy, b: Anatomy, part: str) -> float:
    """How far bone directions of this part can be compared (1: posed alike)."""
    base = part.split(".")[0]
    keys = ("axial", "head") if base == "axial" else (base,)
    vals = [float(np.clip(a.part_dir[k] @ b.part_dir[k], 0.0, 1.0)) ** 2
            for k in keys if k in a.part_dir and k in b.part_dir]
    return min(vals) if vals else 0.0


def _block_part(part: str) -> str:
    """Parts that may pair with each other: a limb with its branches; else itself."""
    base = part.split(".")[0]
    return base if base in ("hind", "fore", "minor") else part


def _limb_coord(an: Anatomy, j: int) -> float:
    """Position along a limb for main-chain and branch joints alike (limb lengths)."""
    return float(an.attach_u[j] + an.u[j]) if an.part[j].endswith(".branch") else float(an.u[j])


def _score_matrix(a: Anatomy, b: Anatomy):
    Js, Jt = len(a.part), len(b.part)
    S = np.full((Js, Jt), -np.inf)
    comp = {}  # (i, k) -> (pos, name_sim, info, geo, trust)
    ca, cb = _concept_counts(a), _concept_counts(b)
    trust_cache = {}
    for i in range(Js):
        pi = a.part[i]
        for k in range(Jt):
            pk = b.part[k]
            if a.side[i] != b.side[k] or _block_part(pi) != _block_part(pk):
                continue
            if pi != pk:
                # A limb's main chain against its branches: where one rig's chain
                # ends at the wrist and the other's at a palm joint beside it.
                pos = 0.7 * np.exp(-((_limb_coord(a, i) - _limb_coord(b, k)) / _SIGMA[pi.split(".")[0]]) ** 2)
            elif pi == "other":
                pos = 0.3
            elif pi.endswith(".branch"):
                # Where it hangs, how far out in limb lengths (finger segments are
                # ~0.035 limb lengths, so this is tight), where it sits beside
                # the other branches (index vs ring), and, weakly, how far along
                # its own reach (which depends on whether a rig has tip joints).
                off = float(np.linalg.norm(a.branch_off[i] - b.branch_off[k]))
                pos = (np.exp(-((a.attach_u[i] - b.attach_u[k]) / 0.1) ** 2)
                       * np.exp(-((a.u[i] - b.u[k]) / 0.03) ** 2)
                       * np.exp(-(off / 0.04) ** 2)
                       * np.exp(-((a.branch_u[i] - b.branch_u[k]) / 0.4) ** 2))
            else:
                pos = np.exp(-((a.u[i] - b.u[k]) / _SIGMA[pi]) ** 2)
                if pi == "axial" and a.girdle[i] != b.girdle[k]:
                    pos *= 0.85
                if pi == "minor":
                    pos *= np.exp(-((a.attach_u[i] - b.attach_u[k]) / 0.2) ** 2)
            ns = name_similarity(a.names[i], b.names[k])
            info = 0.0
            if ns is not None:
                na, nb = a.names[i], b.names[k]
                info = 1.0 / max(ca[(na.concept or na.compact, int(a.side[i]))],
                                 cb[(nb.concept or nb.compact, int(b.side[k]))])
                if na.helper != nb.helper:
                    info = 1.0  # a twist / IK / end-marker joint is never the bone itself
            else:
                ns = 0.0
            if pk not in trust_cache:
                trust_cache[pk] = _part_trust(a, b, pk)
            trust = trust_cache[pk]
            bi, bk = a.bone[i], b.bone[k]
            geo = float(bi @ bk) if (np.any(bi) and np.any(bk)) else 0.0
            if not (np.any(bi) and np.any(bk)):
                trust_ik = 0.0
            else:
                trust_ik = trust
            # Names and geometry scale the structural fit rather than add to it:
            # a name never pulls a joint to a place in the part it does not fit
            # (Kinect's "ShoulderLeft" is an upper arm, Fox's "Leg01" a thigh).
            s = pos * (1.0 + W_NAME * info * ns + W_GEO * trust_ik * geo)
            S[i, k] = s
            comp[(i, k)] = (float(pos), float(ns), float(info), geo, float(trust_ik))
    return S, comp


def _confidence(c, regret):
    """Confidence in ``[0, 1]`` from a pair's cues ``(pos, name, info, geo, trust)``
    and its regret (score lost if it were forbidden)."""
    pos, ns, info, geo, trust = c
    c_pos = 0.75 * pos
    c_name = 0.85 * info * max(ns, 0.0)
    c_geo = 0.6 * trust * max(geo, 0.0)
    conf = 1.0 - (1.0 - c_pos) * (1.0 - c_name) * (1.0 - c_geo)
    if ns < 0:
        conf *= 1.0 + 0.6 * info * ns
    if geo < 0:
        conf *= 1.0 + 0.5 * trust * geo
    conf *= float(np.clip(0.5 + regret, 0.3, 1.0))
    # Near certainty needs the structure to fit too, whatever the names say.
    conf = min(conf, 0.6 + 0.4 * pos)
    return float(np.clip(conf, 0.0, 1.0))


_SIDE_WORD = {1: "left ", -1: "right ", 0: ""}


def _reason(a, b, i, k, c):
    pos, ns, info, geo, trust = c
    part = a.part[i]
    where = {"axial": "midline", "tail": "tail", "hind": "hind limb", "fore": "fore limb",
             "minor": "limb"}.get(part.split(".")[0], part)
    if part.endswith(".branch"):
        where += " branch"
    bits = [f"{_SIDE_WORD[int(a.side[i])]}{where} at {a.u[i]:.2f}/{b.u[k]:.2f}"]
    na, nb = a.names[i], b.names[k]
    if info > 0 and ns >= 0.99:
        bits.append("same name")
    elif info > 0 and ns >= 0.5:
        bits.append(f"names agree ({na.concept or na.compact}~{nb.concept or nb.compact})")
    elif info > 0 and ns > 0:
        bits.append(f"names related ({na.concept or na.compact}~{nb.concept or nb.compact})")
    elif info > 0 and ns < 0:
        bits.append(f"names differ ({na.concept or na.compact}/{nb.concept or nb.compact})")
    if trust > 0.25:
        bits.append("bones point alike" if geo > 0.8 else ("bones differ" if geo < 0.3 else "bones roughly alike"))
    return "; ".join(bits)


def _crosses(anc_s, anc_t, a, x, b, y):
    """Do pairs (a->x) and (b->y) cross ancestry (or share a joint)?"""
    if a == b or x == y:
        return True
    return bool((anc_s[a, b] and anc_t[y, x]) or (anc_s[b, a] and anc_t[x, y]))


def _blocks(a: Anatomy, b: Anatomy, S):
    """Independent sub-problems: pairs are only allowed within one (part, side);
    a limb and its branches (fingers, twist bones) form one part here."""
    keys = {}
    for i in range(len(a.part)):
        keys.setdefault((_block_part(a.part[i]), int(a.side[i])), ([], []))[0].append(i)
    for k in range(len(b.part)):
        key = (_block_part(b.part[k]), int(b.side[k]))
        if key in keys:
            keys[key][1].append(k)
    return [(k[0], np.array(r), np.array(c)) for k, (r, c) in keys.items() if r and c]


def _assign(blocks, W, forbid=frozenset(), only=None):
    """Per-block maximum-score assignment; ``(pairs, total)``."""
    pairs, total = [], 0.0
    for bi, (_, r, c) in enumerate(blocks):
        if only is not None and bi != only:
            continue
        sub = W[np.ix_(r, c)].copy()
        for (i, k) in forbid:
            ii, kk = np.nonzero(r == i)[0], np.nonzero(c == k)[0]
            if len(ii) and len(kk):
                sub[ii[0], kk[0]] = 0.0
        rr, cc = linear_sum_assignment(sub, maximize=True)
        for x, y in zip(rr, cc):
            if sub[x, y] > 0:
                pairs.append((int(r[x]), int(c[y])))
                total += float(sub[x, y])
    return pairs, total


def _first_conflict(pairs, anc_s, anc_t, block_of, strict, br_s, br_t):
    """First two pairs that cross ancestry, or, within one ``strict`` block
    (the midline, a tail) or between branch joints (fingers), do not keep
    ancestry both ways: the spine maps onto the spine in order, one finger
    onto one finger.  A limb's main chain is exempt: rigs hang a thumb from
    the wrist or from a palm joint beside it."""
    for p in range(len(pairs)):
        a, x = pairs[p]
        for q in range(p + 1, len(pairs)):
            b, y = pairs[q]
            if _crosses(anc_s, anc_t, a, x, b, y):
                return pairs[p], pairs[q]
            if (block_of[a] == block_of[b] and (strict[block_of[a]] or (br_s[a] and br_s[b] and br_t[x] and br_t[y]))
                    and (anc_s[a, b] != anc_t[x, y] or anc_s[b, a] != anc_t[y, x])):
                return pairs[p], pairs[q]
    return None


def _old_suggest_mapping(src: Skeleton, tgt: Skeleton, *, min_confidence: float = 0.3,
                    min_score: float = 0.45, max_nodes: int = 400) -> list:
    """Suggested one-to-one correspondence from ``src`` joints to ``tgt`` joints.

    Returns :class:`SuggestedPair` items in source joint order.  The pairs form
    a valid mapping (DESIGN.md): no joint used twice, no crossed ancestry.
    Pairs scoring under ``min_score`` are never proposed; pairs under
    ``min_confidence`` are left out.  The assignment maximises the total
    score subject to the no-crossing rule (and, inside one part of one side,
    to ancestry kept both ways) by branch and bound over conflicting
    pairs (each branch forbids one of them; ``max_nodes`` bounds the search,
    after which crossings are removed greedily, keeping the more confident).
    """
    a, b = analyze(src), analyze(tgt)
    S, comp = _score_matrix(a, b)
    W = np.where(np.isfinite(S) & (S > min_score), S, 0.0)
    blocks = _blocks(a, b, S)
    anc_s, anc_t = src.ancestors(), tgt.ancestors()
    block_of = {}
    for bi, (_, r, c) in enumerate(blocks):
        for i in r:
            block_of[int(i)] = bi
    strict = [key not in ("hind", "fore", "minor") for key, _, _ in blocks]
    br_s = np.array([p.endswith(".branch") for p in a.part])
    br_t = np.array([p.endswith(".branch") for p in b.part])

    best, best_total = None, -np.inf
    stack, nodes, last = [frozenset()], 0, None
    while stack and nodes < max_nodes:
        forbid = stack.pop()
        nodes += 1
        pairs, total = _assign(blocks, W, forbid)
        last = last or pairs
        if total <= best_total + 1e-9:
            continue  # the relaxation bounds this branch: it cannot do better
        x = _first_conflict(pairs, anc_s, anc_t, block_of, strict, br_s, br_t)
        if x is None:
            best, best_total = pairs, total
            continue
        stack.append(forbid | {x[1]})
        stack.append(forbid | {x[0]})
    if best is None:  # search budget spent: greedy repair of the unconstrained optimum
        best = []
        for ik in sorted(last, key=lambda ik: -S[ik]):
            if _first_conflict(best + [ik], anc_s, anc_t, block_of, strict, br_s, br_t) is None:
                best.append(ik)

    # Regret: score lost (within the pair's block) if the pair were forbidden.
    block_total = {}
    out = []
    for i, k in sorted(best):
        bi = block_of[i]
        if bi not in block_total:
            block_total[bi] = _assign(blocks, W, only=bi)[1]
        regret = block_total[bi] - _assign(blocks, W, frozenset({(i, k)}), only=bi)[1]
        conf = _confidence(comp[(i, k)], regret)
        if conf >= min_confidence:
            out.append(SuggestedPair(src.names[i], tgt.names[k], round(conf, 3),
                                     _reason(a, b, i, k, comp[(i, k)])))
    return out


def suggest_mapping(src: Skeleton, tgt: Skeleton, *, min_confidence: float = 0.3,
                    source_motion=None, target_motion=None) -> list:
    """Suggested correspondence from ``src`` joints to ``tgt`` joints.

    Both skeletons are labelled anatomically (:func:`.body_labels.label_body`:
    symmetry, limbs, the floor, the facing, segments; their motions, when
    given, vote for the facing) and joints whose labels agree are paired
    (:func:`.label_match.match_labels`).  Returns :class:`SuggestedPair`
    items in source joint order, a valid map (DESIGN.md); pairs under
    ``min_confidence`` are left out.
    """
    from .body_labels import label_body
    from .label_match import match_labels
    sl, tl = label_body(src, source_motion), label_body(tgt, target_motion)
    return [SuggestedPair(src.names[a], tgt.names[b], round(c, 3), why)
            for a, b, c, why in match_labels(sl, tl) if c >= min_confidence]


def suggestion_json(pairs, source: str = "", target: str = "") -> dict:
    """The mapping-file dict of DESIGN.md (plus a parallel ``confidence`` list)."""
    return {"source": str(source), "target": str(target),
            "pairs": [[p.source, p.target] for p in pairs],
            "confidence": [float(p.confidence) for p in pairs]}
