"""Pair the joints of two labelled skeletons (:mod:`.body_labels`) into a valid map.

:func:`match_labels` pairs joints whose labels agree, side by side:

- one joint a side (a pelvis, a left thigh): the pair;
- chains (the spine, the neck, a tail, and any other label several joints
  share): an order-keeping alignment by place along the chain (arc length),
  a joint one rig has and the other not left out, names breaking ties;
- fingers and toes: the digit chains of one hand are matched by where each
  points from the hand (a frame turning with the hand; names as a cue), the
  knuckles of two matched digits in order from the hand (a digit base
  sitting on the hand only with its like)
(:func:`.label_chains.pairs_for_group`).

The result is then made valid (:mod:`.label_validity`): pairs are kept in order of priority while they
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
lower it) and a reason in words.  numpy.
"""
from __future__ import annotations

import numpy as np

from .body_labels import BodyLabels
from .label_groups import GROUP_CONFIDENCE as _CONF_GROUP
from .label_chains import monotone, pairs_for_group
from .label_groups import group_pairs
from .label_validity import morph_valid, repair, uncross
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
            per_side[side] = [(chain[i], tail[k]) for i, k in monotone(C, gap=0.2)]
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
    # ties in priority go in key order, not set order: the map must not depend
    # on the hash seed (equal-priority groups once came out in set order)
    for key in sorted(set(gs) & set(gt), key=lambda k: (-_PAIRED[k[0]][0], k)):
        lab, side = key
        for a, b in pairs_for_group(sl, tl, lab, gs[key], gt[key]):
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
    kept, kept_prio = uncross(pairs, prio, conf, sl.skeleton.ancestors(), tl.skeleton.ancestors())
    kept, kept_prio = repair(kept, kept_prio, ps, pt, loose)
    extra = [pq for pq in _extend_by_names(sl, tl, kept, ns, nt, info) if info[pq][0] >= min_confidence]
    if extra:  # (checked again: a helper both rigs name alike may nest differently below)
        kept, kept_prio = repair(kept + extra, kept_prio + [0] * len(extra), ps, pt, loose)
    # The right leg's twins of the left leg's pairs that were kept (module doc).
    got = [(twins[pq], p) for pq, p in zip(kept, kept_prio) if pq in twins and info[twins[pq]][0] >= min_confidence]
    kept, kept_prio = kept + [t for t, _ in got], kept_prio + [p for _, p in got]
    if for_morph:
        twin_of = {**{p: q for p, q in twins.items()}, **{q: p for p, q in twins.items()}}
        mprio = kept_prio
        mv, builds = morph_valid(kept, mprio, sl.skeleton, tl.skeleton, twin_of)
        if not builds:
            # No map builds with the roots apart (two bodies each hanging from
            # its own unpaired root, a fish's): pair the roots, as the morph would.
            mv2, builds = morph_valid(kept, mprio, sl.skeleton, tl.skeleton, twin_of, with_roots=True)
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
