"""The structure of a body, found from a skeleton's rest pose (and its motion).

:func:`find_structure` returns a :class:`BodyStructure`: the mirror plane and
each joint's side, the limbs (one-sided subtrees that reach far enough), which
limbs are legs and which arms, the body frame (up, forward, left), the floor,
the pelvis, the spine and head paths and the tails, and the *loose* joints
(one-sided bits too small to be limbs: IK roots, poles, control bones).
Symmetry and limbs come from :mod:`.body_symmetry`, the body's up and floor
and legs against arms from :mod:`.body_limbs`; the steps here are the
pelvis, the midline paths and the facing.
:mod:`.body_labels` reads anatomical labels off the result.  Every step works from
positions and the tree; no joint name is read.  See :mod:`.body_labels` for
the steps and why.

Conventions: positions are world rest positions ``(J, 3)`` in the file's own
unit and axes; directions are unit vectors in the same space.  numpy/scipy only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .body_limbs import legs_and_arms, up_and_floor
from .body_symmetry import Geometry, Limb, find_limbs, geometry, mirror_plane, sides, subtree
from .naming import parse_names
from .quat import cross1, qchain_step_cm, norm1
from .quat_tuple import dist3t
from .skeleton import Skeleton

__all__ = ["Limb", "BodyStructure", "find_structure"]


@dataclass
class BodyStructure:
    """What :func:`find_structure` found (see module doc).  ``side (J,)``:
    +1 left, -1 right, 0 midline; ``loose``: roots of one-sided subtrees that
    are not limbs; ``spine_path``: joints from above the pelvis to the joint
    the arms hang from; ``head_path``: the midline chain beyond it;
    ``tails``: other midline chains off the pelvis; ``cranial``: unit
    direction from the pelvis towards the head."""
    skeleton: Skeleton
    geometry: Geometry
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

    # The rest geometry's arrays (:class:`.body_symmetry.Geometry`), read by the labels.
    P = property(lambda self: self.geometry.P)
    tip = property(lambda self: self.geometry.tip)
    has_tip = property(lambda self: self.geometry.has_tip)
    parents = property(lambda self: self.geometry.parents)
    children = property(lambda self: self.geometry.children)
    size = property(lambda self: self.geometry.size)

    def subtree(self, j: int) -> list:
        return subtree(self.children, j)

    @property
    def kind(self) -> str:
        """``"biped"`` (one pair of legs), ``"quadruped"`` (legs and arms both on
        the floor), ``"legless"`` (a fish, a snake) or ``"other"`` (an insect's
        three or more pairs of legs, or no limbs to tell)."""
        legs = [lm for lm in self.limbs if lm.cls == "leg"]
        arms = [lm for lm in self.limbs if lm.cls == "arm"]
        if self.legless:
            return "legless"
        if len(legs) == 2:
            return "quadruped" if arms and all(lm.grounded for lm in arms) else "biped"
        return "other"

    def bone_vector(self, j: int, chain=None):
        """The bone starting at ``j``: to the next joint of ``chain``, else to
        its farthest child, else to its end site; None for a bare leaf."""
        if chain is not None and j in chain:
            k = chain.index(j)
            if k + 1 < len(chain) and self._below(j, chain[k + 1]):
                return self.P[chain[k + 1]] - self.P[j]
        if self.children[j]:
            c = max(self.children[j], key=lambda c: norm1(self.P[c] - self.P[j]))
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
        return float(norm1(v)) if v is not None else 0.0

    def bone_end(self, j: int, chain=None) -> np.ndarray:
        """Where the bone from ``j`` ends; a bare leaf continues its parent's bone."""
        v = self.bone_vector(j, chain)
        if v is not None and norm1(v) > 1e-9 * self.size:
            return self.P[j] + v
        p = self.parents[j]
        return self.P[j] + (self.P[j] - self.P[p]) if p >= 0 else self.P[j]


def _unit(v):
    n = float(norm1(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


# ---------------------------------------------------------------- main
def find_structure(skel: Skeleton, motion=None, parsed=None) -> BodyStructure:
    """The body's structure (module doc).  ``motion``: optional Motion of
    ``skel`` (its net travel votes for the facing); ``parsed``: its
    :func:`~.naming.parse_names` when the caller has them already."""
    g = geometry(skel)
    notes = []
    n, d0 = mirror_plane(g)
    s0, sub_side = sides(g, n, d0)
    limbs, loose, side = find_limbs(g, n, d0, s0, sub_side)
    pairs = [(a, la.partner) for a, la in enumerate(limbs) if la.side > 0 and la.partner >= 0]
    up, floor, height = up_and_floor(g, limbs, pairs, n, notes)
    legs_and_arms(g, skel, limbs, pairs, up, floor, height)
    legs = [lm for lm in limbs if lm.cls == "leg"]
    arms = [lm for lm in limbs if lm.cls == "arm"]
    anc = skel.ancestors()
    pelvis = _pelvis(g, skel, anc, legs, arms, s0)
    mids = {j for j in range(skel.num_joints) if sub_side[j] not in (1, -1)}
    paths = _midline_paths(g, anc, pelvis, arms, mids, loose, up,
                          parse_names(skel.names) if parsed is None else parsed)
    spine_path, head_path, tails, cranial, legless = paths
    forward = _facing(g, skel, motion, n, up, height, legs, loose, pelvis, head_path, legless, notes)
    left = cross1(up, forward)  # np.cross's terms, without its set-up
    flip = 1 if float(n @ left) >= 0 else -1
    side *= flip
    for lm in limbs:
        lm.side *= flip
    centre = g.P[pelvis] if pelvis is not None else g.P[0]
    return BodyStructure(skel, g, side, limbs, loose, up, forward, left, floor, height, centre, pelvis,
                         spine_path, head_path, tails, cranial, legless, notes)


def _pelvis(g: Geometry, skel, anc, legs, arms, s0):
    """Where the legs and the spine part: the deepest common ancestor of the
    leg and arm roots (of the legs alone if need be); 3ds Max's Biped hangs
    the thighs from its first spine joint just above "Pelvis", so a lone
    midline parent right at it (never the skeleton's root, a rig control)
    is the pelvis.  None without legs."""
    if not legs:
        return None
    P, par, children = g.P, g.parents, g.children
    J = skel.num_joints
    roots = [lm.root for lm in legs] + [lm.root for lm in arms]
    cands = [j for j in range(J) if all(anc[j, r] for r in roots)]
    if not cands:
        cands = [j for j in range(J) if all(anc[j, lm.root] for lm in legs)]
    if not cands:
        return None
    pelvis = max(cands, key=lambda j: skel.depth[j])
    leg_reach = float(np.mean([lm.reach for lm in legs]))
    while par[pelvis] >= 0 and par[par[pelvis]] >= 0 and len(children[par[pelvis]]) == 1 \
            and s0[par[pelvis]] == 0 and norm1(P[par[pelvis]] - P[pelvis]) < 0.15 * leg_reach:
        pelvis = int(par[pelvis])
    return pelvis


def _midline_paths(g: Geometry, anc, pelvis, arms, mids, loose, up, names):
    """``(spine_path, head_path, tails, cranial, legless)``.

    The spine runs from above the pelvis to the joint the arms hang from; the
    head path goes on from there along the midline while one branch leads
    (eyes, ears or a jaw side by side end it); other midline chains off the
    pelvis are tails.  Where arms and legs hang from one joint (a dinosaur
    rig) the head chain is the one running past the arm roots, not the
    longest (a tail).  A legless body (a fish, a snake) is one path, head
    first (:func:`_legless_body`)."""
    P, par, children, tip, has_tip, ext, size = g.P, g.parents, g.children, g.tip, g.has_tip, g.ext, g.size
    J = len(P)
    # On lists and floats (dist3t: norm1's left-to-right sum of squares), as
    # geometry's reach: the same numbers without numpy's set-up per joint.
    ext_l, nxt_l, P_l, tip_on = [0.0] * J, [-1] * J, P.tolist(), has_tip.tolist()
    for j in range(J - 1, -1, -1):
        if j not in mids:
            continue
        best = float(norm1(tip[j] - P[j])) if tip_on[j] else 0.0
        pj = P_l[j]
        for c in children[j]:
            if c in mids:
                v = dist3t(P_l[c], pj) + ext_l[c]
                if v > best + 1e-12:
                    best, nxt_l[j] = v, c
        ext_l[j] = best
    mid_ext = np.array(ext_l, float)
    mid_nxt = np.array(nxt_l, np.full(1, -1).dtype)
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
        # No arms: the head path is the midline chain up from the pelvis.  Where
        # names say which chain holds the head (an insect's head beside its
        # longer abdomen), they decide; geometry cannot.
        cs = [c for c in children[pelvis] if c in mids]
        k = pelvis
        if cs:
            named = [c for c in cs if any(names[q].concept == "head" for q in subtree(children, c))]
            pool = named if len(named) == 1 else cs
            c = max(pool, key=lambda c: mid_ext[c] + float((P[c] - P[pelvis]) @ up))
            head_path.append(c)
            k = c
    if arms and girdle == pelvis:
        cs = [c for c in children[k] if c in mids and c not in on_spine]
        arm_at = np.mean([P[lm.root] for lm in arms], axis=0)
        if cs:
            def nearest(c):
                sub = [q for q in subtree(children, c) if q in mids]
                return float(np.min(np.linalg.norm(P[sub] - arm_at, axis=1)))
            c = min(cs, key=nearest)
            head_path.append(int(c))
            k = c
    while True:
        cs = [c for c in children[k] if c not in on_spine and (k != start or c in mids)]
        if not cs:
            break
        r = sorted(((float(norm1(P[c] - P[k])) + ext[c], c) for c in cs), reverse=True)
        if r[0][1] not in mids or (len(r) > 1 and r[0][0] < 1.5 * r[1][0] and k != start):
            break  # several alike branches (eyes, ears, jaw) or a one-sided one: the chain ends here
        k = r[0][1]
        head_path.append(int(k))
    tails = []
    if pelvis is not None:
        used = on_spine | set(head_path)
        for c in children[pelvis]:
            # Long chains, and shorter ones (a deer's) with joints of their own.
            reach = mid_ext[c] + norm1(P[c] - P[pelvis])
            if c in mids and c not in used and (reach >= 0.15 * size or (reach >= 0.05 * size and mid_nxt[c] >= 0)):
                chain = [c]
                k = c
                while mid_nxt[k] >= 0:
                    k = mid_nxt[k]
                    chain.append(int(k))
                tails.append(chain)
    legless = pelvis is None
    if legless:
        head_path = _legless_body(P, par, mids - set(loose), [lm.root for lm in arms])
        base = P[head_path[-1]] if head_path else P[start]
        far = P[head_path[0]] if head_path else (P[girdle] if girdle is not None else base + up)
    else:
        base = P[pelvis]
        far = P[head_path[-1]] if head_path else (P[girdle] if girdle is not None else base + up)
    cranial = _unit(far - base)
    if not np.any(cranial):
        cranial = up
    return spine_path, head_path, tails, cranial, legless


def _facing(g: Geometry, skel, motion, n, up, height, legs, loose, pelvis, head_path, legless, notes):
    """Forward: one of the two directions across the mirror plane and up,
    chosen by a vote of cues: toes point forward (a real toe bone or end site;
    a bare leaf's extrapolated bone is the shin's slant, backward on a hock),
    knee poles stand in front of the knees, a horizontal body has its head
    in front, the motion travels forward."""
    P, children, tip, has_tip, size = g.P, g.children, g.tip, g.has_tip, g.size
    f0 = _unit(cross1(n, up))
    vote = 0.0
    floor = float(g.all_points.dot(up).min())
    for lm in legs:
        last = lm.chain[-1]
        if float(P[last] @ up) - floor > 0.15 * height:
            continue  # a leg in the air (a flying wasp's) points anywhere
        if has_tip[last]:
            v = tip[last] - P[last]
        elif len(lm.chain) > 1:
            v = P[last] - P[lm.chain[-2]]
            if abs(float(v @ up)) > 0.5 * float(norm1(v)):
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
    elif legless and len(head_path) > 1:
        vote += float((P[head_path[0]] - P[head_path[-1]]) @ f0) / size
    if motion is not None and motion.num_frames > 1:
        idx = [0, motion.num_frames - 1]
        lp = motion.local_pos[idx] if motion.local_pos is not None else None
        body = pelvis if pelvis is not None else 0
        wp = _path_positions(skel, motion.local_rot[idx], motion.root_pos[idx], lp, body)
        travel = np.asarray(wp[:, 1] - wp[:, 0], float)
        if norm1(travel - (travel @ up) * up) > 0.2 * size:
            vote += float(travel @ f0) / size
    if abs(vote) < 1e-3:
        notes.append("facing: no geometric cue found; assumed +Z-like default")
    return f0 if vote >= 0 else -f0


def _path_positions(skel, local_rot, root_pos, local_pos, j):
    """World position ``(3, N)`` of joint ``j`` over ``N`` poses (``local_rot (N, J,
    4)``, ``root_pos (N, 3)``, ``local_pos (N, J, 3)`` or None): FK down the
    path from the root to ``j`` alone, with :func:`.fk.fk`'s own step
    (:func:`.quat.qchain_step_cm`, elementwise), so the numbers are fk's bit
    for bit; the whole skeleton's FK was ~1 ms of a first sight for two frames."""
    path = [int(j)]
    while path[-1] > 0:
        path.append(int(skel.parents[path[-1]]))
    path = path[::-1]  # root first
    n, N = len(path), root_pos.shape[0]
    L = np.ascontiguousarray(np.asarray(local_rot, np.float64)[:, path].transpose(2, 1, 0))  # (4, n, N)
    src = skel.offsets[path][None] if local_pos is None else np.asarray(local_pos, np.float64)[:, path]
    T = np.ascontiguousarray(np.broadcast_to(src, (N, n, 3)).transpose(2, 1, 0))
    R, P = np.empty((4, n, N)), np.empty((3, n, N))
    R[:, 0] = L[:, 0]
    P[:, 0] = np.asarray(root_pos, np.float64).T
    for i in range(1, n):
        qchain_step_cm(R, P, L, T, i - 1, slice(i, i + 1))
    return P[:, -1]


def _legless_body(P, par, mids, fin_roots):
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
            w = float(norm1(P[j] - P[p]))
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

