"""Which limbs are legs and which arms, and the body's up and floor (:mod:`.body_structure`'s step 2).

:func:`up_and_floor`: *up* is opposite to where the limb pairs hang (snapped
to the file's axes unless the mirror plane says the rig is turned), the floor
the lowest point along it; :func:`legs_and_arms`: the pairs whose ends lie
on the floor and carry the body are legs (hind legs: the pair hanging from
the ancestor girdle), the other the arms (front legs, fins).  Limbs are
:class:`.body_symmetry.Limb`; positions world rest positions ``(J, 3)`` in
the file's unit and axes.  No joint name is read but as the last tie-break
(:func:`_fore_vote`).  numpy only.
"""
from __future__ import annotations

import numpy as np

from .body_symmetry import Geometry

_COS_5 = np.cos(np.radians(5.0))  # (numpy's own, once)

__all__ = ["up_and_floor", "legs_and_arms"]


def _unit(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


def _snap(v, exact=False):
    """The signed coordinate axis nearest ``v`` (files are modelled on their
    axes); with ``exact``, ``v`` itself (a rig turned in its file)."""
    u = _unit(v)
    if exact:
        return u
    k = int(np.argmax(np.abs(u)))
    out = np.zeros(3)
    out[k] = 1.0 if u[k] >= 0 else -1.0
    return out


def up_and_floor(g: Geometry, limbs, pairs, n, notes):
    """``(up, floor, height)``: up is opposite to where the limb pairs hang
    (their lateral part removed), on the file's axes when the mirror plane is
    (an oblique plane says the rig is turned); +Y without two limb pairs."""
    P = g.P
    down = np.zeros(3)
    for a, b in pairs:
        for lm in (limbs[a], limbs[b]):
            v = P[lm.chain[-1]] - P[lm.chain[0]]
            down += v - (v @ n) * n
    up = np.array([0.0, 1.0, 0.0])
    if len(pairs) >= 2 and np.linalg.norm(down) > 1e-9:
        on_axes = float(np.max(np.abs(n))) > _COS_5
        cand = _snap(-down, exact=not on_axes)
        if abs(float(cand @ n)) < 0.5:
            up = _unit(cand - (cand @ n) * n)  # in the mirror plane
    if abs(float(up @ n)) > 0.9:
        notes.append("the mirror plane is horizontal; up axis unclear")
    hgt = g.all_points @ up
    floor = float(hgt.min())
    return up, floor, max(float(hgt.max() - floor), 1e-9)


def legs_and_arms(g: Geometry, skel, limbs, pairs, up, floor, height):
    """Set ``cls`` and ``grounded`` of the limb pairs: legs reach the floor
    and carry the body (three or more pairs of one build are all legs: an
    insect); of two such pairs the one hanging from the ancestor girdle is
    the hind pair (legs), the other the fore pair (arms); a lone pair is legs
    only where it holds the body up (a ray's wings lie level with it)."""
    P, par, tip, has_tip = g.P, g.parents, g.tip, g.has_tip

    def end_low(lm):
        last = lm.chain[-1]
        if has_tip[last]:
            e = tip[last]
        elif len(lm.chain) > 1:  # a bare leaf: its bone continues the one before
            e = P[last] + (P[last] - P[lm.chain[-2]])
        else:
            e = P[last]
        return (min(float(e @ up), float(P[last] @ up)) - floor) / height

    def hangs(lm):
        if lm.small:
            return False  # appendages small next to the body (fins) carry nothing
        gi = par[lm.root] if par[lm.root] >= 0 else lm.root
        last = lm.chain[-1]
        end = tip[last] if has_tip[last] else P[last]
        return float((P[gi] - end) @ up) >= 0.15 * lm.reach

    def set_cls(pair, cls, grounded=None):
        for i in pair:
            limbs[i].cls = cls
            if grounded is not None:
                limbs[i].grounded = grounded

    floor_pairs = [pr for pr in pairs if max(end_low(limbs[pr[0]]), end_low(limbs[pr[1]])) < 0.2
                   and hangs(limbs[pr[0]]) and hangs(limbs[pr[1]])]
    for pr in floor_pairs:
        set_cls(pr, limbs[pr[0]].cls, True)
    other = sorted([pr for pr in pairs if pr not in floor_pairs], key=lambda pr: -limbs[pr[0]].reach)
    alike = _alike_pairs(limbs, pairs)
    if len(alike) >= 3 and len(alike) > len(floor_pairs):
        floor_pairs = alike  # (whether or not they stand on the floor in the rest pose)
        for pr in alike:
            set_cls(pr, limbs[pr[0]].cls, True)
        other = [pr for pr in other if pr not in alike]
    anc = skel.ancestors()
    if len(floor_pairs) >= 3:
        for pr in floor_pairs:
            set_cls(pr, "leg")
    elif len(floor_pairs) == 2:
        hind, fore = floor_pairs
        g1, g2 = par[limbs[hind[0]].root], par[limbs[fore[0]].root]
        if g1 != g2 and g1 >= 0 and g2 >= 0 and anc[g2, g1]:
            hind, fore = fore, hind  # the ancestor girdle is the hind one
        elif g1 == g2 or not anc[g1, g2]:
            # One girdle for both pairs: geometry cannot tell front from back
            # here, so the chains' names vote (front/fore/arm/hand vs back/hind/leg/foot).
            if _fore_vote(skel.names, limbs[hind[0]].chain) > _fore_vote(skel.names, limbs[fore[0]].chain):
                hind, fore = fore, hind
        set_cls(hind, "leg")
        set_cls(fore, "arm")
    elif len(floor_pairs) == 1 and (other or _holds_body_up(limbs[floor_pairs[0][0]], P, par, up)):
        set_cls(floor_pairs[0], "leg")
        if other:
            set_cls(other[0], "arm")
    elif len(floor_pairs) == 1:
        set_cls(floor_pairs[0], "arm", False)  # one pair level with the body: fins
    elif other:
        set_cls(other[0], "arm")


def _holds_body_up(lm, P, par, up) -> bool:
    """A lone limb pair is a pair of legs when its girdle stands above the
    limb's end by half the limb's reach (a body on two legs), not level with
    it (a ray's wings)."""
    g = par[lm.root] if par[lm.root] >= 0 else lm.root
    return float((P[g] - P[lm.chain[-1]]) @ up) >= 0.5 * lm.reach


def _alike_pairs(limbs, pairs):
    """The largest set of limb pairs with one chain length and reaches within 30%."""
    best = []
    for a, _ in pairs:
        group = [(x, y) for x, y in pairs if len(limbs[x].chain) == len(limbs[a].chain)
                 and abs(limbs[x].reach - limbs[a].reach) <= 0.3 * max(limbs[x].reach, limbs[a].reach)]
        if len(group) > len(best):
            best = group
    return best


_FORE = ("front", "fore", "arm", "hand", "shoulder", "wrist", "elbow", "clav", "fin", "flipper")
_HIND = ("back", "hind", "rear", "leg", "foot", "hip", "knee", "ankle", "thigh")


def _fore_vote(names, chain) -> int:
    """Names along a chain saying front limb (> 0) or hind limb (< 0): the
    last cue, used only where geometry and topology cannot tell."""
    v = 0
    for j in chain:
        nm = names[j].lower()
        v += sum(w in nm for w in _FORE) - sum(w in nm for w in _HIND)
    return v
