"""Which pairs of a map the morph's meta-skeleton can hold.

A game rig's foot is often an *IK effector* (:mod:`.ik_rig`): it hangs from
the rig's root or an IK control, outside its leg's chain.  Retargeting pairs
it with the other figure's foot and puts it back at the leg's end
(:mod:`.retarget`), but the meta-skeleton (:mod:`.meta_skeleton`) is one tree
for both figures: a pair must nest under the same pair on both sides, and a
foot under its shin on one side and under the root on the other cannot.  So
for the morph, a pair with an effector (or a joint of an effector's subtree:
its toes, its hoof) on exactly one side is left unpaired: each figure keeps
its own foot (the rig's clip bakes the foot at the leg's end), the source's
shrinks away and the rig's grows in.  A pair with effectors on both sides
stays (both hang outside their legs the same way).

Two rigs whose roots are both in no pair (a game rig's armature root on the
floor, holding the body and the IK controls) get their roots paired for the
morph: the one tree then has a top both sides share, so the body and the
controls hanging from each root nest under it the same way (without it a
horse into a stag was refused: each root lay above pairs with different
unpaired joints above them).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .correspondence import BoundMapping, Mapping
from .ik_rig import find_ik_rig
from .skeleton import Skeleton

__all__ = ["effector_mask", "morph_mapping", "without_pairs"]


def effector_mask(skel: Skeleton) -> np.ndarray:
    """``(J,)`` bool: the IK effectors of ``skel`` and their subtrees."""
    eff = list(find_ik_rig(skel).effectors)
    mask = np.zeros(skel.num_joints, bool)
    if eff:
        anc = skel.ancestors()
        mask[eff] = True
        mask |= anc[eff].any(axis=0)
    return mask


def morph_mapping(bound: BoundMapping) -> tuple:
    """``(mapping, dropped)``: ``bound.mapping`` without the pairs that have an
    IK effector (or its subtree) on one side only, and those pairs
    (``[(source name, target name), ...]``, file order); with the two roots
    paired where neither is in a pair (module docstring).  Returns the mapping
    itself when nothing changes."""
    m = bound.mapping
    S, T = bound.source, bound.target
    ms, mt = effector_mask(S), effector_mask(T)
    keep = [ms[S.joint(a)] == mt[T.joint(b)] for a, b in m.pairs]
    roots = (S.names[0], T.names[0])
    add_roots = all(a != roots[0] for a, _ in m.pairs) and all(b != roots[1] for _, b in m.pairs)
    if all(keep) and not add_roots:
        return m, []
    dropped = [p for p, k in zip(m.pairs, keep) if not k]
    kept = without_pairs(m, dropped)
    if add_roots:
        kept = replace(kept, pairs=kept.pairs + (roots,),
                       confidence=None if kept.confidence is None else kept.confidence + (1.0,),
                       lines=None if kept.lines is None else kept.lines + (None,))
    return kept, dropped


def without_pairs(m: Mapping, drop) -> Mapping:
    """``m`` without the pairs ``drop`` (``(source name, target name)``s), their
    confidences, lines, and the twists of target joints left in no pair."""
    drop = set(map(tuple, drop))
    keep = [p not in drop for p in m.pairs]
    pick = (lambda xs: None if xs is None else tuple(x for x, k in zip(xs, keep) if k))
    names = {b for (_, b), k in zip(m.pairs, keep) if k}
    twist = {t: v for t, v in m.twist.items() if t in names}
    tl = None if m.twist_lines is None else {t: v for t, v in m.twist_lines.items() if t in names}
    return replace(m, pairs=pick(m.pairs), confidence=pick(m.confidence), lines=pick(m.lines),
                   twist=twist, twist_lines=tl)
