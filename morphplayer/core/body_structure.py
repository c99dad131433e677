"""The structure of a body, found from a skeleton's rest pose (and its motion).

:func:`find_structure` returns a :class:`BodyStructure`: the mirror plane and
each joint's side, the limbs (one-sided subtrees that reach far enough), which
limbs are legs and which arms, the body frame (up, forward, left), the floor,
the pelvis, the spine and head paths and the tails, and the *loose* joints
(one-sided bits too small to be limbs: IK roots, poles, control bones).
:mod:`.body_labels` reads anatomical labels off it.  Every step works from
positions and the tree; no joint name is read.  See :mod:`.body_labels` for
the steps and why.

Conventions: positions are world rest positions ``(J, 3)`` in the file's own
unit and axes; directions are unit vectors in the same space.  numpy only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .skeleton import Skeleton

__all__ = ["Limb", "BodyStructure", "find_structure"]


@dataclass
class Limb:
    """One limb: ``chain`` from its root (helpers first) out along its main
    path; ``helpers``: how many leading chain joints are midline helpers
    pulled in (CMU's ``LHipJoint`` sits on the pelvis); ``side`` +1 left /
    -1 right; ``cls``: ``"leg"``, ``"arm"`` or ``"minor"``; ``reach``: the
    chain's length; ``partner``: index of the mirror limb or -1."""
    root: int
    chain: list
    helpers: int
    side: int
    reach: float
    cls: str = "minor"
    partner: int = -1
    grounded: bool = False
    small: bool = False


@dataclass
class BodyStructure:
    """What :func:`find_structure` found (see module doc).  ``side (J,)``:
    +1 left, -1 right, 0 midline; ``loose``: roots of one-sided subtrees that
    are not limbs; ``spine_path``: joints from above the pelvis to the joint
    the arms hang from; ``head_path``: the midline chain beyond it;
    ``tails``: other midline chains off the pelvis; ``cranial``: unit
    direction from the pelvis towards the head."""
    skeleton: Skeleton
    P: np.ndarray
    tip: np.ndarray
    has_tip: np.ndarray
    parents: np.ndarray
    children: list
    size: float
    side: np.ndarray
    limbs: list
    loose: list
    up: np.ndarray
    forward: np.ndarray
    left: np.ndarray
    floor: float
    height: float
    centre: np.ndarray
    pelvis: int | None
    spine_path: list
    head_path: list
    tails: list
    cranial: np.ndarray
    legless: bool = False
    notes: list = field(default_factory=list)

    def subtree(self, j: int) -> list:
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.children[k])
        return out

    def bone_vector(self, j: int, chain=None):
        """The bone starting at ``j``: to the next joint of ``chain``, else to
        its farthest child, else to its end site; None for a bare leaf."""
        if chain is not None and j in chain:
            k = chain.index(j)
            if k + 1 < len(chain) and self._below(j, chain[k + 1]):
                return self.P[chain[k + 1]] - self.P[j]
        if self.children[j]:
            c = max(self.children[j], key=lambda c: np.linalg.norm(self.P[c] - self.P[j]))
            return self.P[c] - self.P[j]
        if self.has_tip[j]:
            return self.tip[j] - self.P[j]
        return None

    def _below(self, a: int, b: int) -> bool:
        """Is ``b`` a descendant of ``a`` (a chain may skip a twist joint)?"""
        while b >= 0:
            b = self.parents[b]
            if b == a:
                return True
        return False

    def bone_length(self, j: int, chain=None) -> float:
        v = self.bone_vector(j, chain)
        return float(np.linalg.norm(v)) if v is not None else 0.0

    def bone_end(self, j: int, chain=None) -> np.ndarray:
        """Where the bone from ``j`` ends; a bare leaf continues its parent's bone."""
        v = self.bone_vector(j, chain)
        if v is not None and np.linalg.norm(v) > 1e-9 * self.size:
            return self.P[j] + v
        p = self.parents[j]
        return self.P[j] + (self.P[j] - self.P[p]) if p >= 0 else self.P[j]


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


# ---------------------------------------------------------------- symmetry
def _mirror_plane(P, par, children, tol, ext):
    """``(n, d0)``: the plane reflecting most joints onto joints.  Candidates:
    the coordinate axes and the directions between sibling joints that stand
    apart (a rotated rig's own lateral axis)."""
    J = len(P)
    cands = [np.eye(3)[k] for k in range(3)]
    for ch in children:
        for a in range(len(ch)):
            for b in range(a + 1, len(ch)):
                # Siblings that start on one spot (CMU's hip joints) tell the
                # plane further down, where their farthest-reaching chains part.
                x, y = ch[a], ch[b]
                for _ in range(8):
                    if np.linalg.norm(P[x] - P[y]) > 2 * tol or not children[x] or not children[y]:
                        break
                    x = max(children[x], key=lambda c: ext[c])
                    y = max(children[y], key=lambda c: ext[c])
                d = P[x] - P[y]
                if np.linalg.norm(d) > 2 * tol:
                    cands.append(_unit(d))
        if len(cands) > 40:
            break
    best, best_score = (np.array([1.0, 0.0, 0.0]), float(np.median(P[:, 0]))), -1.0
    # Sibling subtrees alike in size (limb pairs hanging from one joint): a
    # body's plane puts them on opposite sides however they are posed.
    members = [[j] for j in range(J)]
    for j in range(J - 1, 0, -1):
        members[par[j]].extend(members[j])
    sib = [(np.array(members[a]), np.array(members[b])) for ch in children for i, a in enumerate(ch)
           for b in ch[i + 1:] if len(members[a]) == len(members[b]) and len(members[a]) >= 2
           and abs(ext[a] - ext[b]) <= 0.1 * max(ext[a], ext[b])]  # mirror limbs reach alike
    for ci, n in enumerate(cands):
        h = P @ n
        for d0 in (float(np.median(h)), float(h[0]), float(0.5 * (h.min() + h.max()))):
            R = P - 2.0 * (h - d0)[:, None] * n
            dist = np.linalg.norm(R[:, None, :] - P[None, :, :], axis=-1) if J <= 600 else None
            off = np.abs(h - d0) > tol
            if dist is None:
                from scipy.spatial import cKDTree
                dd, _ = cKDTree(P).query(R)
                hit = dd < tol
            else:
                hit = dist.min(1) < tol
            score = float((hit & off).sum() + 0.25 * (~off).sum())
            for ma, mb in sib:
                ha, hb = float((h[ma] - d0).mean()), float((h[mb] - d0).mean())
                if ha * hb < 0 and min(abs(ha), abs(hb)) > tol:
                    score += 0.5 * (len(ma) + len(mb))
            # Files are modelled on their axes, and most with X across the body
            # (glTF, Blender, Maya, Z-up BVH alike): another plane must do clearly better.
            score /= (1.0 if ci == 0 else 1.15 if ci < 3 else 1.3)
            if score > best_score + 1e-9:
                best, best_score = (n, d0), score
    return best


# ---------------------------------------------------------------- main
def find_structure(skel: Skeleton, motion=None) -> BodyStructure:
    """The body's structure (module doc).  ``motion``: optional Motion of
    ``skel`` (its net travel votes for the facing)."""
    J = skel.num_joints
    par = np.asarray(skel.parents)
    _, P = skel.rest_world()
    P = np.asarray(P, float)
    children = [[] for _ in range(J)]
    for j in range(1, J):
        if par[j] >= 0:
            children[par[j]].append(j)
    tip = np.full((J, 3), np.nan)
    if len(skel.end_parents):
        E = skel.rest_end_positions()
        for e, p in enumerate(skel.end_parents):
            if np.isnan(tip[p, 0]) or np.linalg.norm(E[e] - P[p]) > np.linalg.norm(tip[p] - P[p]):
                tip[p] = E[e]
    has_tip = ~np.isnan(tip[:, 0])
    allp = np.concatenate([P, tip[has_tip]]) if has_tip.any() else P
    size = float(max(np.ptp(allp, axis=0).max(), 1e-9))
    bones = np.linalg.norm(P[1:] - P[par[1:]], axis=1) if J > 1 else np.ones(1)
    bones = bones[bones > 1e-6 * size]
    # Mirror tolerance: a fraction of the figure, but under half a typical bone
    # (a long tail must not make the whole body "on the plane").
    tol = min(0.04 * size, 0.25 * float(np.median(bones))) if len(bones) else 0.04 * size
    notes = []

    # Reach of each subtree from each joint down its farthest path.
    ext = np.zeros(J)
    nxt = np.full(J, -1)
    for j in range(J - 1, -1, -1):
        best = float(np.linalg.norm(tip[j] - P[j])) if has_tip[j] else 0.0
        for c in children[j]:
            v = float(np.linalg.norm(P[c] - P[j])) + ext[c]
            if v > best + 1e-12:
                best, nxt[j] = v, c
        ext[j] = best

    # ---- symmetry: sides relative to the plane normal (sign fixed later)
    n, d0 = _mirror_plane(P, par, children, tol, ext)
    h = P @ n - d0
    s0 = np.where(np.abs(h) > tol, np.sign(h), 0).astype(int)
    # A subtree is one-sided when it reaches off the plane on one side and no
    # joint of it strays past half the tolerance to the other (small rest-pose
    # asymmetries, an ear posed a little wider, stay midline).
    hi = h.copy()
    lo = h.copy()
    for j in range(J - 1, 0, -1):
        p = par[j]
        hi[p] = max(hi[p], hi[j])
        lo[p] = min(lo[p], lo[j])
    sub_side = np.full(J, 2, int)  # +-1 one-sided, 0 midline only, 2 both sides
    sub_side[(hi <= tol) & (lo >= -tol)] = 0
    sub_side[(hi > tol) & (lo > -0.5 * tol)] = 1
    sub_side[(lo < -tol) & (hi < 0.5 * tol)] = -1

    # ---- one-sided subtrees: limbs or loose bits
    cands = []  # (root, chain, helpers, side, reach)
    for j in range(J):
        p = par[j]
        if sub_side[j] in (1, -1) and (p < 0 or sub_side[p] == 2 or sub_side[p] == 0):
            chain = [j]
            k = j
            while nxt[k] >= 0:
                k = nxt[k]
                chain.append(k)
            # Leading joints on the midline are helpers (CMU's LHipJoint at the pelvis).
            helpers = 0
            while helpers < len(chain) - 1 and s0[chain[helpers]] == 0:
                helpers += 1
            cands.append((j, chain, helpers, int(sub_side[j]), float(ext[j])))

    def has_bone(chain):
        return len(chain) > 1 or bool(has_tip[chain[0]])

    limbs = [Limb(r, c, hp, sg, rc) for r, c, hp, sg, rc in cands if rc >= 0.12 * size and has_bone(c)]
    _partner(limbs, P, children, n, d0, tol)
    if not any(lm.partner >= 0 for lm in limbs):
        # No limb pair at the body's scale (a fish): small mirrored appendages
        # (pectoral fins) are the limbs.
        limbs += [Limb(r, c, hp, sg, rc, small=True) for r, c, hp, sg, rc in cands
                  if 0.03 * size <= rc < 0.12 * size and has_bone(c)]
        _partner(limbs, P, children, n, d0, tol)
    # A long one-sided chain with no mirror (a tail or a neck bent aside in the
    # rest pose) belongs to the midline; short unmatched bits are loose.
    keep = [lm for lm in limbs if lm.partner >= 0]
    for lm in limbs:
        if lm.partner < 0 and lm.reach >= 0.12 * size:
            for k in _sub(children, lm.root):
                sub_side[k] = 0
                s0[k] = 0
    limbs = keep
    _partner(limbs, P, children, n, d0, tol)
    in_limb = {lm.root for lm in limbs}
    loose = [r for r, c, hp, sg, rc in cands if r not in in_limb and sub_side[r] != 0]
    side = np.zeros(J, int)
    for lm in limbs:
        side[_sub(children, lm.root)] = lm.side
    for r in loose:
        side[_sub(children, r)] = int(sub_side[r])
    # Midline leaves hanging straight off the root (targets, trackers) are loose too.
    for j in range(1, J):
        if s0[j] == 0 and sub_side[j] == 0 and not children[j] and par[j] == 0 and not has_tip[j]:
            loose.append(j)

    pairs = [(a, la.partner) for a, la in enumerate(limbs) if la.side > 0 and la.partner >= 0]

    # ---- up: opposite to where the limbs hang (lateral part removed)
    down = np.zeros(3)
    for a, b in pairs:
        for lm in (limbs[a], limbs[b]):
            v = P[lm.chain[-1]] - P[lm.chain[0]]
            down += v - (v @ n) * n
    up = np.array([0.0, 1.0, 0.0])
    if len(pairs) >= 2 and np.linalg.norm(down) > 1e-9:
        # A mirror plane on the file's axes says the file is modelled on them:
        # up is an axis too; an oblique plane says the rig is turned.
        on_axes = float(np.max(np.abs(n))) > np.cos(np.radians(5.0))
        cand = _snap(-down, exact=not on_axes)
        if abs(float(cand @ n)) < 0.5:
            up = _unit(cand - (cand @ n) * n)  # in the mirror plane
    if abs(float(up @ n)) > 0.9:
        notes.append("the mirror plane is horizontal; up axis unclear")
    hgt = allp @ up
    floor = float(hgt.min())
    height = max(float(hgt.max() - floor), 1e-9)

    def end_low(lm):
        last = lm.chain[-1]
        if has_tip[last]:
            e = tip[last]
        elif len(lm.chain) > 1:  # a bare leaf: its bone continues the one before
            e = P[last] + (P[last] - P[lm.chain[-2]])
        else:
            e = P[last]
        return (min(float(e @ up), float(P[last] @ up)) - floor) / height

    # ---- legs and arms
    def hangs(lm):
        # Legs carry the body: they drop from their girdle (a fish's fins and a
        # ray's wings spread level with it).
        if lm.small:
            return False  # appendages small next to the body (fins) carry nothing
        g = par[lm.root] if par[lm.root] >= 0 else lm.root
        last = lm.chain[-1]
        end = tip[last] if has_tip[last] else P[last]
        return float((P[g] - end) @ up) >= 0.15 * lm.reach

    floor_pairs = [(a, b) for a, b in pairs if max(end_low(limbs[a]), end_low(limbs[b])) < 0.2
                   and hangs(limbs[a]) and hangs(limbs[b])]
    for a, b in floor_pairs:
        limbs[a].grounded = limbs[b].grounded = True
    other_pairs = sorted([pr for pr in pairs if pr not in floor_pairs], key=lambda pr: -limbs[pr[0]].reach)
    anc = skel.ancestors()
    alike = _alike_pairs(limbs, pairs)
    if len(alike) >= 3 and len(alike) > len(floor_pairs):
        # Three or more limb pairs of one build (an insect, a spider): all legs,
        # whether or not they stand on the floor in the rest pose.
        floor_pairs = alike
        for a, b in alike:
            limbs[a].grounded = limbs[b].grounded = True
        other_pairs = [pr for pr in other_pairs if pr not in alike]
    if len(floor_pairs) >= 3:
        for a, b in floor_pairs:
            limbs[a].cls = limbs[b].cls = "leg"
    elif len(floor_pairs) == 2:
        (a1, b1), (a2, b2) = floor_pairs
        g1, g2 = par[limbs[a1].root], par[limbs[a2].root]
        if g1 != g2 and (anc[g2, g1] if g1 >= 0 and g2 >= 0 else False):
            (a1, b1), (a2, b2) = (a2, b2), (a1, b1)  # the ancestor girdle is the hind one
        elif g1 == g2 or not anc[g1, g2]:
            # One girdle for both pairs: geometry cannot tell front from back
            # here, so the chains' names vote (front/fore/arm/hand vs back/hind/leg/foot).
            if _fore_vote(skel.names, limbs[a1].chain) > _fore_vote(skel.names, limbs[a2].chain):
                (a1, b1), (a2, b2) = (a2, b2), (a1, b1)
        limbs[a1].cls = limbs[b1].cls = "leg"
        limbs[a2].cls = limbs[b2].cls = "arm"
    elif len(floor_pairs) == 1 and (other_pairs or _holds_body_up(limbs[floor_pairs[0][0]], P, par, up)):
        a, b = floor_pairs[0]
        limbs[a].cls = limbs[b].cls = "leg"
        if other_pairs:
            a, b = other_pairs[0]
            limbs[a].cls = limbs[b].cls = "arm"
    elif len(floor_pairs) == 1:
        # One pair, lying level with the body (a ray's wings): fins, not legs.
        a, b = floor_pairs[0]
        limbs[a].cls = limbs[b].cls = "arm"
        limbs[a].grounded = limbs[b].grounded = False
    elif other_pairs:
        a, b = other_pairs[0]
        limbs[a].cls = limbs[b].cls = "arm"
    legs = [lm for lm in limbs if lm.cls == "leg"]
    arms = [lm for lm in limbs if lm.cls == "arm"]

    # ---- pelvis, spine path, head path, tails
    pelvis = None
    if legs:
        roots = [lm.root for lm in legs] + [lm.root for lm in arms]
        cands = [j for j in range(J) if all(anc[j, r] for r in roots)]
        if not cands:
            cands = [j for j in range(J) if all(anc[j, lm.root] for lm in legs)]
        pelvis = max(cands, key=lambda j: skel.depth[j]) if cands else None
        if pelvis is not None:
            # 3ds Max's Biped hangs the thighs from its first spine joint, just
            # above "Pelvis": a lone midline parent right at it is the pelvis.
            leg_reach = float(np.mean([lm.reach for lm in legs]))
            while par[pelvis] >= 0 and par[par[pelvis]] >= 0 and len(children[par[pelvis]]) == 1 \
                    and s0[par[pelvis]] == 0 and np.linalg.norm(P[par[pelvis]] - P[pelvis]) < 0.15 * leg_reach:
                pelvis = int(par[pelvis])  # (never the skeleton's root: that is the rig's control)
    body_mid = [j for j in range(J) if sub_side[j] != 1 and sub_side[j] != -1]
    mid_ext = np.zeros(J)
    mid_nxt = np.full(J, -1)
    mids = set(body_mid)
    for j in range(J - 1, -1, -1):
        if j not in mids:
            continue
        best = float(np.linalg.norm(tip[j] - P[j])) if has_tip[j] else 0.0
        for c in children[j]:
            if c in mids:
                v = float(np.linalg.norm(P[c] - P[j])) + mid_ext[c]
                if v > best + 1e-12:
                    best, mid_nxt[j] = v, c
        mid_ext[j] = best
    girdle = par[arms[0].root] if arms else None
    spine_path = []
    if pelvis is not None and girdle is not None and girdle >= 0 and (girdle == pelvis or anc[pelvis, girdle]):
        k = girdle
        while k != pelvis:
            spine_path.append(int(k))
            k = par[k]
        spine_path.reverse()
    head_path = []
    start = girdle if girdle is not None and girdle >= 0 else pelvis
    if start is None:
        start = 0
    on_spine = set(spine_path) | ({pelvis} if pelvis is not None else set())
    k = start
    if girdle is None and pelvis is not None:
        # No arms: the head path is the longest midline chain up from the pelvis.
        cs = [c for c in children[pelvis] if c in mids]
        k = pelvis
        if cs:
            c = max(cs, key=lambda c: mid_ext[c] + float(np.linalg.norm(P[c] - P[pelvis])) * 0
                    + float((P[c] - P[pelvis]) @ up))
            head_path.append(c)
            k = c
    if arms and girdle == pelvis:
        # Arms and legs hang from one joint (a dinosaur rig): the head chain is
        # the midline chain that runs past the arm roots, not the longest (a tail).
        cs = [c for c in children[k] if c in mids and c not in on_spine]
        arm_at = np.mean([P[lm.root] for lm in arms], axis=0)
        if cs:
            def nearest(c):
                sub = [q for q in _sub(children, c) if q in mids]
                return float(np.min(np.linalg.norm(P[sub] - arm_at, axis=1)))
            c = min(cs, key=nearest)
            head_path.append(int(c))
            k = c
    while True:
        cs = [c for c in children[k] if c not in on_spine and (k != start or c in mids)]
        if not cs:
            break
        r = sorted(((float(np.linalg.norm(P[c] - P[k])) + ext[c], c) for c in cs), reverse=True)
        if r[0][1] not in mids or (len(r) > 1 and r[0][0] < 1.5 * r[1][0] and k != start):
            break  # several alike branches (eyes, ears, jaw) or a one-sided one: the chain ends here
        k = r[0][1]
        head_path.append(int(k))
    tails = []
    if pelvis is not None:
        used = on_spine | set(head_path)
        for c in children[pelvis]:
            reach = mid_ext[c] + np.linalg.norm(P[c] - P[pelvis])
            if c in mids and c not in used and (reach >= 0.15 * size or (reach >= 0.05 * size and mid_nxt[c] >= 0)):
                chain = [c]
                k = c
                while mid_nxt[k] >= 0:
                    k = mid_nxt[k]
                    chain.append(int(k))
                tails.append(chain)
    # Tails: also shorter chains (a deer's) when they have joints of their own.
    legless = pelvis is None
    body_path = []
    if legless:
        body_path = _legless_body(P, par, children, mids - set(loose), [lm.root for lm in arms])
        head_path = body_path
        start = body_path[0] if body_path else 0
    base = P[pelvis] if pelvis is not None else P[body_path[-1] if body_path else start]
    far = P[head_path[-1]] if head_path and not legless else (
        P[body_path[0]] if body_path else (P[girdle] if girdle is not None else base + up))
    cranial = _unit(far - base)
    if not np.any(cranial):
        cranial = up

    # ---- facing: a vote of cues on forward = +-(n x up)
    f0 = _unit(np.cross(n, up))
    vote = 0.0
    for lm in legs:
        # Toes point forward: only a real toe bone or end site says so (a bare
        # leaf's extrapolated bone is the shin's slant, backward on a hock).
        last = lm.chain[-1]
        if has_tip[last]:
            v = tip[last] - P[last]
        elif len(lm.chain) > 1:
            v = P[last] - P[lm.chain[-2]]
            if abs(float(v @ up)) > 0.5 * float(np.linalg.norm(v)):
                continue  # a steep last bone is a shin or a cannon, not a toe
        else:
            continue
        v = v - (v @ up) * up
        vote += 2.0 * float(v @ f0) / size
    for lm in legs:
        if len(lm.chain) > lm.helpers + 1:
            knee = P[lm.chain[lm.helpers + 1]]
            for j in loose:
                if not children[j] and abs(float((P[j] - knee) @ n)) < 0.1 * size \
                        and abs(float((P[j] - knee) @ up)) < 0.25 * height:
                    vote += float((P[j] - knee) @ f0) / size
    if head_path and pelvis is not None:
        vote += float((P[head_path[-1]] - P[pelvis]) @ f0) / size
    elif legless and len(body_path) > 1:
        vote += float((P[body_path[0]] - P[body_path[-1]]) @ f0) / size
    if motion is not None and motion.num_frames > 1:
        from .fk import fk
        idx = [0, motion.num_frames - 1]
        lp = motion.local_pos[idx] if motion.local_pos is not None else None
        _, wp = fk(skel, motion.local_rot[idx], motion.root_pos[idx], lp)
        body = pelvis if pelvis is not None else 0
        travel = np.asarray(wp[1, body] - wp[0, body], float)
        if np.linalg.norm(travel - (travel @ up) * up) > 0.2 * size:
            vote += float(travel @ f0) / size
    forward = f0 if vote >= 0 else -f0
    if abs(vote) < 1e-3:
        notes.append("facing: no geometric cue found; assumed +Z-like default")
    left = np.cross(up, forward)
    flip = 1 if float(n @ left) >= 0 else -1
    side *= flip
    for lm in limbs:
        lm.side *= flip
    centre = P[pelvis] if pelvis is not None else P[0]
    return BodyStructure(skel, P, tip, has_tip, par, children, size, side, limbs, loose, up, forward, left,
                         floor, height, centre, pelvis, spine_path, head_path, tails, cranial, legless, notes)


def _partner(limbs, P, children, n, d0, tol):
    """Pair each left limb with its mirror on the right (``Limb.partner``,
    an index into ``limbs``): by where the reflected chain end and root land,
    or, for a limb posed unlike its mirror (one arm raised), by its root and
    the subtree's shape."""
    for lm in limbs:
        lm.partner = -1
    for a, la in enumerate(limbs):
        if la.partner >= 0 or la.side <= 0:
            continue
        end_a = P[la.chain[-1]]
        ref = end_a - 2.0 * (end_a @ n - d0) * n
        best, bd = -1, np.inf
        for b, lb in enumerate(limbs):
            if lb.side >= 0 or lb.partner >= 0:
                continue
            d = float(np.linalg.norm(P[lb.chain[-1]] - ref)) + float(
                np.linalg.norm(P[lb.root] - (P[la.root] - 2.0 * (P[la.root] @ n - d0) * n)))
            if d < bd:
                best, bd = b, d
        if best >= 0 and bd < 0.5 * max(la.reach, limbs[best].reach) + 2 * tol:
            la.partner, limbs[best].partner = best, a
            continue
        # A limb posed unlike its mirror (one arm raised in the rest pose): its
        # root still mirrors the other's, and the two subtrees have one shape.
        ra = P[la.root] - 2.0 * (P[la.root] @ n - d0) * n
        for b, lb in enumerate(limbs):
            if lb.side < 0 and lb.partner < 0 and np.linalg.norm(P[lb.root] - ra) < 2 * tol \
                    and len(_sub(children, lb.root)) == len(_sub(children, la.root)):
                la.partner, lb.partner = b, a
                break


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


def _legless_body(P, par, children, mids, fin_roots):
    """A legless body's midline (a fish, a snake) as one path, head first: the
    longest midline path, whose head end is the one nearer the fins, or
    without fins the one nearer the skeleton's root along the path (rigs grow
    the head chain short and the tail long from the body's root)."""
    mids = sorted(mids)
    if not mids:
        return []
    adj = {j: [] for j in mids}
    for j in mids:
        p = par[j]
        if p >= 0 and p in adj:
            w = float(np.linalg.norm(P[j] - P[p]))
            adj[j].append((p, w))
            adj[p].append((j, w))

    def far(a):
        dist, prev, stack = {a: 0.0}, {a: -1}, [a]
        while stack:
            x = stack.pop()
            for y, w in adj[x]:
                if y not in dist:
                    dist[y], prev[y] = dist[x] + w, x
                    stack.append(y)
        b = max(dist, key=dist.get)
        return b, prev

    a, _ = far(mids[0])
    b, prev = far(a)
    path = [b]
    while prev[path[-1]] >= 0:
        path.append(prev[path[-1]])
    if fin_roots:
        fin = np.mean([P[par[r]] if par[r] >= 0 else P[r] for r in fin_roots], axis=0)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P[path], axis=0), axis=1))])
        k = int(np.argmin(np.linalg.norm(P[path] - fin, axis=1)))
        if arc[k] > arc[-1] - arc[k]:
            path.reverse()
    else:
        root = min(path, key=lambda j: (par[j] >= 0, j))
        k = path.index(root)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P[path], axis=0), axis=1))])
        if arc[k] > arc[-1] - arc[k]:
            path.reverse()
    return [int(j) for j in path]


def _sub(children, j):
    out, stack = [], [j]
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(children[k])
    return out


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
