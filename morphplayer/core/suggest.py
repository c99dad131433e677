"""Automatic bone-correspondence suggestion (goes past paper 3.1, which leaves it to the user).

``suggest_mapping(src, tgt)`` proposes pairs ``(source joint, target joint)``
with a confidence in ``[0, 1]`` and a reason in words; joints without a
partner (a fox's tail, a man's fingers on a fox, IK controls and poles) stay
unpaired.

How: each skeleton is read as a body (:mod:`.body_structure`: its mirror
plane, limbs, floor, facing; :mod:`.body_labels`: an anatomical label per
joint: pelvis, spine, neck, head, clavicle, upper arm, forearm, hand,
fingers, thigh, shin, foot, toes, tail, helpers), from geometry and topology
first and names only as a cue, so that two skeletons of different
conventions and species meet in one vocabulary; joints whose labels agree are
then paired side by side, chains by their place along the chain
(:mod:`.label_match`), and the map is repaired into one the meta-skeleton
accepts.  The result is a valid mapping: one-to-one but for a legless
body's tail on both legs of the other (:mod:`.label_match`) and a source
joint on the target's several joints of one segment (its three neck
joints: :mod:`.label_groups`, one-to-many), no crossed
ancestry, each pair hanging from the same pair on both sides (IK effectors
excepted).
numpy/scipy only.
"""
from __future__ import annotations

from dataclasses import dataclass

from .body_labels import label_body
from .label_match import match_labels
from .skeleton import Skeleton

__all__ = ["SuggestedPair", "suggest_mapping", "suggestion_json"]


@dataclass(frozen=True)
class SuggestedPair:
    """One suggested correspondence: joint names, confidence in ``[0, 1]``, why."""
    source: str
    target: str
    confidence: float
    reason: str


def suggest_mapping(src: Skeleton, tgt: Skeleton, *, min_confidence: float = 0.3,
                    source_motion=None, target_motion=None, for_morph: bool = False,
                    one_to_many: bool = True) -> list:
    """Suggested correspondence from ``src`` joints to ``tgt`` joints.

    Both skeletons are labelled anatomically (:func:`.body_labels.label_body`:
    symmetry, limbs, the floor, the facing, segments; their motions, when
    given, vote for the facing) and joints whose labels agree are paired
    (:func:`.label_match.match_labels`).  Returns :class:`SuggestedPair`
    items in source joint order, a valid map (DESIGN.md); pairs under
    ``min_confidence`` are left out.  ``for_morph``: a map the morph's
    meta-skeleton accepts too (a game rig's IK feet stay unpaired: pairs must
    nest the same way in both rigs), what the player asks for.
    ``one_to_many``: a source joint also drives the target's other joints of
    its segment (a second and third neck joint, metatarsals under the foot,
    a fan of palm bones: :mod:`.label_groups`); off, the map is one-to-one
    (but for legs onto a tail) and the map of B onto A is its inverse.
    """
    sl, tl = label_body(src, source_motion), label_body(tgt, target_motion)
    return [SuggestedPair(src.names[a], tgt.names[b], round(c, 3), why)
            for a, b, c, why in match_labels(sl, tl, for_morph, min_confidence, one_to_many)]


def suggestion_json(pairs, source: str = "", target: str = "") -> dict:
    """The mapping-file dict of DESIGN.md (plus a parallel ``confidence`` list)."""
    return {"source": str(source), "target": str(target),
            "pairs": [[p.source, p.target] for p in pairs],
            "confidence": [float(p.confidence) for p in pairs]}
