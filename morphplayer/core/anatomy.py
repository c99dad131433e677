"""The anatomy of a skeleton, found from its rest pose: the first step of
bone-correspondence suggestion (:mod:`.suggest`).

:func:`analyze` works from the rest pose by FK, never assuming which axis is up:

- *symmetry*: the mirror plane that maps most joints onto joints (candidate
  planes from pairs of sibling subtrees, scored on the joints they
  reflect onto each other and on tree shape, refined on mirrored roots);
  sibling subtrees that are mirror images become left/right *limbs*, the
  rest is the *midline*.  Names fix which side is left; without side names
  the ventral direction (where limbs and toes point, away from the spine)
  does;
- *parts*: the two longest limb pairs are the primary limbs; the one whose
  girdle (the midline joint it hangs from) is the ancestor of the other is
  the *hind* pair (a human's legs, a dog's hind legs), the other the *fore*
  pair (arms, front legs).  The midline is cut into base (above the hind
  girdle: a ground ``root``), trunk (hind girdle to fore girdle), head
  chain (beyond the fore girdle) and tail (the other midline chain off the
  hind girdle).  A limb's *main chain* follows its dominant child down to
  the extremity; the rest (fingers, twist bones) are branches;
- *coordinates*: arc length along each part, normalised by that part's
  length (so a man's shin and a fox's shin sit at the same place whatever
  the body's size or proportions), and bone directions in the body's own
  frame (lateral, cranial, ventral), so a Z-up rig or a figure lying along
  +X compares like a Y-up one.

numpy only; names (:mod:`.naming`) sharpen what geometry finds.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from .naming import parse_names
from .skeleton import Skeleton

__all__ = ["Anatomy", "analyze"]


@dataclass
class Anatomy:
    """What :func:`analyze` found in one skeleton (arrays are ``(J,)`` unless noted).

    ``side``: +1 left, -1 right, 0 midline.  ``part``: ``"axial"``, ``"tail"``,
    ``"hind"``, ``"fore"``, ``"minor"`` (further limb pairs), ``"<limb>.branch"``
    (fingers, twist bones), ``"axial.branch"``, ``"other"``.  ``u``: position
    along the part (axial: base <= 0, trunk 0..1, head chain 1..2; limbs and
    tail 0..1 to the last joint; branches: offset from the attach point over
    the limb length, with ``attach_u`` the attach point's ``u`` and
    ``branch_u`` the offset over the branch's own reach, tip = 1;
    ``branch_off (J, 3)`` the offset from the attach joint in limb lengths, in
    a frame that turns with the limb: incoming bone, body ventral, their cross).
    ``frame (3, 3)``: rows lateral (to the left), cranial, ventral, in world
    coordinates; ``bone (J, 3)``: unit bone directions in that frame (zero
    where a bone has no length).  ``girdle``: the hind/fore girdle joints.
    """
    skeleton: Skeleton
    names: list
    pos: np.ndarray
    scale: float
    side: np.ndarray
    part: list
    u: np.ndarray
    attach_u: np.ndarray
    branch_u: np.ndarray
    branch_off: np.ndarray
    girdle: np.ndarray
    frame: np.ndarray
    bone: np.ndarray
    part_dir: dict
    symmetric: bool
    chirality: str  # "names", "geometry" or "none"
    notes: list = field(default_factory=list)


# ---------------------------------------------------------------- helpers
def _unit(v, eps=1e-12):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > eps, v / np.maximum(n, eps), 0.0)


def _children(parents):
    ch = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            ch[p].append(j)
    return ch


def _subtrees(children, J):
    sub = [None] * J
    for j in range(J - 1, -1, -1):  # depth-first order: children after parents
        s = [j]
        for c in children[j]:
            s.extend(sub[c])
        sub[j] = s
    return sub


def _mirror(P, n, d0):
    return P - 2.0 * ((P @ n) - d0)[:, None] * n


def _sibling_pairs(P, children, sub, ext, tol):
    """Candidate mirror pairs of sibling subtrees ``(a, b, pa, pb)``.

    Siblings of similar size and reach; ``pa``/``pb`` are the first positions
    down their dominant chains that stand apart (CMU's LHipJoint/RHipJoint
    both sit at the hips: their children LeftUpLeg/RightUpLeg tell the plane).
    """
    out = []
    for ch in children:
        for a, b in combinations(ch, 2):
            if min(len(sub[a]), len(sub[b])) < 0.5 * max(len(sub[a]), len(sub[b])):
                continue
            if min(ext[a], ext[b]) < 0.6 * max(ext[a], ext[b]):
                continue  # mirror limbs reach equally far
            x, y = a, b
            for _ in range(8):
                if np.linalg.norm(P[x] - P[y]) > tol / 2 or not children[x] or not children[y]:
                    break
                x = max(children[x], key=lambda c: ext[c])
                y = max(children[y], key=lambda c: ext[c])
            if np.linalg.norm(P[x] - P[y]) > tol / 2:
                out.append((a, b, P[x], P[y]))
    return out


def _shapes(children):
    """Canonical tree-shape id of every subtree (equal ids: same shape)."""
    J = len(children)
    ids, table = [0] * J, {}
    for j in range(J - 1, -1, -1):
        key = tuple(sorted(ids[c] for c in children[j]))
        ids[j] = table.setdefault(key, len(table))
    return ids


def _mirror_plane(P, pairs, sub, tol, shape=None):
    """Best mirror plane ``(n, d0, score)`` from candidate pairs, or None.

    A plane is scored by the joints of the subtree pairs whose roots it
    mirrors that it reflects onto joints of the other subtree, plus the other
    joints lying on it (the midline); it is refined from the mirrored roots.
    Joints of a pair of the same tree shape that do not reflect count half:
    a rest pose with one arm raised still scores the body's plane highest,
    while a spine and a pair of legs hanging from one joint (mirrored roots
    under their bisector, different shapes) score little.
    """
    J = len(P)
    best = None
    for a0, b0, pa0, pb0 in pairs:
        n = _unit(pa0 - pb0)
        d0 = float(n @ (pa0 + pb0) / 2)
        for _ in range(3):
            ok = [(pa, pb, a, b) for a, b, pa, pb in pairs
                  if np.linalg.norm(_mirror(pa[None], n, d0)[0] - pb) < tol]
            covered = np.zeros(J, bool)   # inside a pair whose roots mirror
            matched = np.zeros(J, bool)   # ... and reflected onto the other side's joints
            alike = np.zeros(J, bool)     # ... or at least in a pair of the same tree shape
            for _, _, a, b in ok:
                sa, sb = np.asarray(sub[a]), np.asarray(sub[b])
                covered[sa] = covered[sb] = True
                if shape is not None and shape[a] == shape[b]:
                    alike[sa] = alike[sb] = True
                for x, y in ((sa, sb), (sb, sa)):
                    D = np.linalg.norm(_mirror(P[x], n, d0)[:, None, :] - P[y][None], axis=-1)
                    matched[x[D.min(1) < tol]] = True
            on = (~covered) & (np.abs(P @ n - d0) < tol)
            # Posed limbs (an arm raised in the rest pose) still count half.
            score = float(matched.sum() + on.sum() + 0.5 * (alike & ~matched).sum())
            if not ok:
                break
            diff = np.array([pa - pb for pa, pb, _, _ in ok])
            diff *= np.sign(diff @ n)[:, None]
            n2 = _unit(diff.sum(0))
            mids = [float(n2 @ (pa + pb) / 2) for pa, pb, _, _ in ok] + list(P[on] @ n2)
            n, d0 = n2, float(np.median(mids))
        if ok and (best is None or score > best[2]):
            best = (n, d0, score)
    if best is None or best[2] < 0.6 * J:
        return None
    return best


def _chain_from(start, children, ext, arc, stop_small=0.25):
    """Main chain from ``start``: follow the dominant child down to the extremity.

    Stops at a leaf, where no child dominates (>= 1.2x the next child's
    reach: a twist bone along the forearm does not stop it), or where the
    children are small next to the chain so far and none reaches twice as far
    as the next (fingers at a hand stop it; a toe beside a heel bone does
    not).  ``ext[c]``: reach of ``c``'s subtree from ``c``'s parent;
    ``arc[j]``: distance along the chain so far.
    """
    chain = [start]
    j = start
    while children[j]:
        ch = sorted(children[j], key=lambda c: -ext[c])
        if len(ch) > 1:
            ratio = ext[ch[0]] / max(ext[ch[1]], 1e-12)
            if ratio < 1.2 or (ratio < 2.0 and ext[ch[0]] < stop_small * max(arc[j], 1e-12)):
                break
        j = ch[0]
        chain.append(j)
    return chain


# ---------------------------------------------------------------- analysis
def analyze(skel: Skeleton) -> Anatomy:
    """Symmetry, parts, part coordinates and body frame of one skeleton (see module doc)."""
    J = skel.num_joints
    par = np.asarray(skel.parents)
    _, P = skel.rest_world()
    P = np.asarray(P, float)
    ends = skel.rest_end_positions() if len(skel.end_parents) else np.zeros((0, 3))
    allp = np.concatenate([P, ends]) if len(ends) else P
    scale = float(max(np.ptp(allp, axis=0).max(), 1e-9))
    tol = 0.05 * scale
    eps = 1e-4 * scale
    names = parse_names(skel.names)
    children = _children(par)
    sub = _subtrees(children, J)
    anc = skel.ancestors()
    notes = []

    edge = np.zeros(J)
    edge[1:] = np.linalg.norm(P[1:] - P[par[1:]], axis=1)
    # End sites count in a subtree's reach (a thumb whose bone is its end site).
    end_len = np.zeros(J)
    for e, p in enumerate(skel.end_parents):
        end_len[p] = max(end_len[p], float(np.linalg.norm(ends[e] - P[p])))
    ext = np.zeros(J)  # reach of j's subtree measured from j's parent
    for j in range(J - 1, -1, -1):
        ext[j] = edge[j] + max([ext[c] for c in children[j]] + [end_len[j]])

    # ---- symmetry -> sides
    side = np.zeros(J, int)
    pairs = _sibling_pairs(P, children, sub, ext, tol)
    plane = _mirror_plane(P, pairs, sub, tol, _shapes(children))
    symmetric = plane is not None
    limb_pairs = []  # (girdle, left_root, right_root)
    if symmetric:
        n, d0, _ = plane
        labelled = np.zeros(J, bool)
        cand = []
        for a, b, pa, pb in pairs:
            g = par[a]
            err = float(np.linalg.norm(_mirror(pa[None], n, d0)[0] - pb))
            da, db = float(pa @ n - d0), float(pb @ n - d0)
            # Limbs hang from the midline: a pair of mirrored children under an
            # off-plane joint (an IK "gun" bone at one hand) is not a limb pair.
            if err < tol and abs(float(P[g] @ n - d0)) < tol and np.sign(da) != np.sign(db):
                cand.append((int(skel.depth[g]), err, a, b, da))
        for _, err, a, b, da in sorted(cand):  # outermost first, best mirrors first
            if labelled[a] or labelled[b]:
                continue
            s_ = 1 if da > 0 else -1
            side[sub[a]] = s_
            side[sub[b]] = -s_
            labelled[sub[a]] = True
            labelled[sub[b]] = True
            limb_pairs.append((int(par[a]), a, b) if s_ > 0 else (int(par[a]), b, a))
        # Lone off-plane joints outside mirrored limbs (props, asymmetric bits).
        offp = (~labelled) & (np.abs(P @ n - d0) > tol)
        side[offp] = np.sign(P[offp] @ n - d0).astype(int)
    else:
        n = None
        side = np.array([nm.side for nm in names], int)
        notes.append("no mirror symmetry found; sides from names only")

    # Names decide which geometric side is left, when they mark sides.
    chirality = "none"
    if symmetric:
        vote = sum(nm.side * side[j] for j, nm in enumerate(names) if nm.side and side[j])
        if vote < 0:
            side = -side
            n = -n
            d0 = -d0
            limb_pairs = [(g, r, l) for g, l, r in limb_pairs]
        if vote != 0:
            chirality = "names"

    # ---- limbs: primary pairs by length, hind/fore by ancestry of the girdles
    def main_chain(root, girdle):
        return _chain_from(root, children, ext, _ArcDict(P, par, girdle))

    limb_info = []
    for g, l, r in limb_pairs:
        cl, cr = main_chain(l, g), main_chain(r, g)
        length = 0.5 * (_chain_len(P, g, cl, names) + _chain_len(P, g, cr, names))
        limb_info.append({"girdle": g, "roots": (l, r), "chains": (cl, cr), "len": length})
    limb_info.sort(key=lambda d: -d["len"])
    primary = [d for d in limb_info[:2] if d["len"] > 0.2 * (limb_info[0]["len"] if limb_info else 0)]
    minor = [d for d in limb_info if d not in primary]
    if len(primary) == 2:
        a, b = primary
        ga, gb = a["girdle"], b["girdle"]
        if anc[gb, ga] or (ga == gb and _limb_is_fore(names, a) and not _limb_is_fore(names, b)):
            a, b = b, a
        elif not anc[ga, gb] and ga != gb and skel.depth[gb] < skel.depth[ga]:
            a, b = b, a
        a["cls"], b["cls"] = "hind", "fore"
    elif len(primary) == 1:
        primary[0]["cls"] = "fore" if _limb_is_fore(names, primary[0]) else "hind"
    for d in minor:
        d["cls"] = "minor"
    limbs = primary + minor

    part = ["other"] * J
    u = np.zeros(J)
    attach_u = np.zeros(J)
    branch_u = np.zeros(J)
    branch_off = np.zeros((J, 3))
    branch_attach = {}  # branch joint -> (attach joint, limb length)
    girdle = np.zeros(J, bool)
    chain_next = np.full(J, -1)  # next joint along the part's main path (bone direction)

    minor_limbs = []
    for d in limbs:
        g = d["girdle"]
        for root, chain in zip(d["roots"], d["chains"]):
            L = max(_chain_len(P, g, chain, names), eps)
            arc = 0.0
            prev = g
            on_chain = set(chain)
            for j in chain:
                arc += float(np.linalg.norm(P[j] - P[prev]))
                prev = j
                part[j] = d["cls"]
                u[j] = arc / L
            for a_, b_ in zip(chain[:-1], chain[1:]):
                chain_next[a_] = b_
            minor_limbs.append((d, chain))
            # Branches (fingers, twist bones): offset from the attach point.
            for j in sub[root]:
                if j in on_chain:
                    continue
                a_ = j
                while a_ not in on_chain:
                    a_ = par[a_]
                part[j] = d["cls"] + ".branch"
                attach_u[j] = u[a_]
                u[j] = _path_len(P, par, a_, j) / L
                b_ = j
                while par[b_] != a_:
                    b_ = par[b_]
                branch_u[j] = _path_len(P, par, a_, j) / max(ext[b_], eps)
                branch_attach[j] = (a_, L)

    # ---- midline: trunk, head chain, tail, base
    mid = [j for j in range(J) if side[j] == 0 and part[j] == "other"]
    midset = set(mid)
    hind = next((d["girdle"] for d in limbs if d["cls"] == "hind"), None)
    fore = next((d["girdle"] for d in limbs if d["cls"] == "fore"), None)
    mid_children = [[c for c in children[j] if c in midset] for j in range(J)]
    mid_ext = np.zeros(J)
    for j in range(J - 1, -1, -1):
        if j in midset:
            mid_ext[j] = edge[j] + max([mid_ext[c] for c in mid_children[j]] + [end_len[j]])

    def mid_chain(start):
        """Longest midline path below ``start`` (excluded)."""
        out, j = [], start
        while mid_children[j]:
            j = max(mid_children[j], key=lambda c: mid_ext[c])
            out.append(j)
        return out

    root_mid = 0 if 0 in midset else (mid[0] if mid else None)
    if hind is None and fore is None and root_mid is not None:
        hind = root_mid
        path = mid_chain(hind)
        fore = path[-1] if path else hind
    elif hind is None:
        hind = root_mid if root_mid is not None else fore
    elif fore is None:
        path = mid_chain(hind)
        fore = path[-1] if path else hind
    trunk = []
    if hind is not None and fore is not None:
        if fore == hind or anc[hind, fore]:
            j = fore
            while j != hind:
                trunk.append(j)
                j = par[j]
            trunk.append(hind)
            trunk.reverse()
        else:  # unusual: girdles on separate branches; trunk is their path via the LCA
            up_f, j = [], fore
            while j >= 0 and not (anc[j, hind] or j == hind):
                up_f.append(j)
                j = par[j]
            up_h, k = [], hind
            while k != j:
                up_h.append(k)
                k = par[k]
            trunk = up_h + [j] + up_f[::-1]
    Lt = max(sum(float(np.linalg.norm(P[b] - P[a])) for a, b in zip(trunk[:-1], trunk[1:])), eps)
    if trunk:
        arc = 0.0
        for k, j in enumerate(trunk):
            if k:
                arc += float(np.linalg.norm(P[j] - P[trunk[k - 1]]))
                chain_next[trunk[k - 1]] = j
            if j in midset:
                part[j], u[j] = "axial", arc / Lt
        girdle[hind] = girdle[fore] = True
        tset = set(trunk)
        # Head chain: the longest midline path beyond the fore girdle.
        hc = [c for c in mid_children[fore] if c not in tset]
        if hc:
            start = max(hc, key=lambda c: mid_ext[c])
            chain = [start] + mid_chain(start)
            Lh = max(_chain_len(P, fore, chain, names), eps)
            arc, prev = 0.0, fore
            chain_next[fore] = start
            for j in chain:
                arc += float(np.linalg.norm(P[j] - P[prev]))
                chain_next[prev] = j
                prev = j
                part[j], u[j] = "axial", 1.0 + arc / Lh
        # Tail: the longest other midline path off the hind girdle.
        # (a real chain: small midline bones at the hips are branches, not a tail)
        tc = [c for c in mid_children[hind] if c not in tset and part[c] == "other"
              and mid_ext[c] >= 0.3 * Lt]
        if tc:
            start = max(tc, key=lambda c: mid_ext[c])
            chain = [start] + mid_chain(start)
            Ltl = max(_chain_len(P, hind, chain, names), eps)
            arc, prev = 0.0, hind
            for j in chain:
                arc += float(np.linalg.norm(P[j] - P[prev]))
                if prev != hind:
                    chain_next[prev] = j
                prev = j
                part[j], u[j] = "tail", arc / Ltl
        # Base: ancestors of the hind girdle, u <= 0 in trunk lengths.
        j, arc = par[hind], 0.0
        prev = hind
        while j >= 0:
            arc += float(np.linalg.norm(P[prev] - P[j]))
            if part[j] == "other" and j in midset:
                part[j], u[j] = "axial", -min(arc / Lt, 3.0)
                chain_next[j] = prev
            prev = j
            j = par[j]
    # Remaining midline joints: branches of the axial parts (jaw, eyes, IK roots).
    for j in mid:
        if part[j] == "other":
            a_ = par[j]
            while a_ >= 0 and part[a_] not in ("axial", "tail"):
                a_ = par[a_]
            if a_ >= 0:
                part[j] = "axial.branch"
                attach_u[j] = u[a_] + (2.0 if part[a_] == "tail" else 0.0)
                u[j] = _path_len(P, par, a_, j) / Lt
                b_ = j
                while par[b_] != a_:
                    b_ = par[b_]
                branch_u[j] = _path_len(P, par, a_, j) / max(ext[b_], eps)

    # Further limb pairs (IK bones, breasts, wings on a biped...) are told
    # apart by where along the body they hang.
    for d, chain in minor_limbs:
        if d["cls"] == "minor":
            g = d["girdle"]
            gu = u[g] if part[g] == "axial" else (2.0 + u[g] if part[g] == "tail" else -5.0)
            attach_u[chain] = gu

    # ---- body frame: lateral (left), cranial, ventral
    cran = P[fore] - P[hind] if (fore is not None and hind is not None) else np.zeros(3)
    if np.linalg.norm(cran) < eps:
        head_end = max(range(J), key=lambda j: u[j] if part[j] == "axial" else -1e9)
        cran = P[head_end] - P[root_mid if root_mid is not None else 0]
    if np.linalg.norm(cran) < eps:
        cran = np.array([0.0, 1.0, 0.0])
    if n is None:
        # No symmetry: take the widest direction across the cranial axis as lateral.
        c = _unit(cran)
        Q = P - P.mean(0)
        Q = Q - np.outer(Q @ c, c)
        w, V = np.linalg.eigh(Q.T @ Q)
        n = V[:, -1]
    lat = _unit(n)
    cran = _unit(cran - (cran @ lat) * lat)
    if not np.any(cran):
        cran = _unit(np.cross(lat, [0.0, 0.0, 1.0])) if abs(lat[1]) > 0.9 else _unit(np.cross([0.0, 1.0, 0.0], lat))
    vent = np.cross(lat, cran)
    if symmetric and chirality == "none":
        # No side names: limbs and toes point ventrally, and ventral = left x cranial.
        cue = 0.0
        for d in limbs[:2]:
            for chain in d["chains"]:
                cue += float((P[chain[-1]] - P[d["girdle"]]) @ vent)
        if cue < 0:
            lat, vent = -lat, -vent
            side = -side
        chirality = "geometry" if cue != 0 else "none"
    frame = np.stack([lat, cran, vent])

    # Branch offsets (which finger is which) in a frame turning with the limb,
    # so a T-pose hand and an A-pose hand compare alike.
    for j, (a_, L) in branch_attach.items():
        k = a_
        while k > 0 and np.linalg.norm(P[k] - P[par[k]]) <= eps:
            k = par[k]
        e1 = _unit(P[k] - P[par[k]]) if k > 0 else cran
        e2 = _unit(vent - (vent @ e1) * e1)
        if not np.any(e2):
            e2 = _unit(lat - (lat @ e1) * e1)
        e3 = np.cross(e1, e2) * (side[j] if side[j] else 1)  # mirrored on the right
        branch_off[j] = np.stack([e1, e2, e3]) @ (P[j] - P[a_]) / L

    # ---- bone directions in the body frame
    bone = np.zeros((J, 3))
    for j in range(J):
        k = chain_next[j]
        if k < 0:
            ch = sorted(children[j], key=lambda c: -ext[c])
            k = ch[0] if ch else -1
        v = None
        seen = 0
        while k >= 0 and seen < J:
            v = P[k] - P[j]
            if np.linalg.norm(v) > eps:
                break
            nxt = chain_next[k]
            if nxt < 0:
                ch = sorted(children[k], key=lambda c: -ext[c])
                nxt = ch[0] if ch else -1
            k, seen = nxt, seen + 1
        if (v is None or np.linalg.norm(v) <= eps) and end_len[j] > eps:
            e = int(np.nonzero(np.asarray(skel.end_parents) == j)[0][0])
            v = ends[e] - P[j]
        if v is not None and np.linalg.norm(v) > eps:
            bone[j] = frame @ _unit(v)

    part_dir = {"axial": np.array([0.0, 1.0, 0.0])}
    for d in limbs:
        if d["cls"] in part_dir:
            continue
        vs = []
        for chain in d["chains"]:
            v = frame @ _unit(P[chain[-1]] - P[d["girdle"]])
            v[0] *= side[chain[0]]  # mirror the right limb onto the left
            vs.append(v)
        part_dir[d["cls"]] = _unit(np.mean(vs, axis=0))
    tails = [j for j in range(J) if part[j] == "tail"]
    if tails and hind is not None:
        part_dir["tail"] = frame @ _unit(P[max(tails, key=lambda j: u[j])] - P[hind])
    heads = [j for j in range(J) if part[j] == "axial" and u[j] > 1.0]
    if heads and fore is not None:
        part_dir["head"] = frame @ _unit(P[max(heads, key=lambda j: u[j])] - P[fore])

    return Anatomy(skel, names, P, scale, side, part, u, attach_u, branch_u, branch_off, girdle, frame, bone,
                   part_dir, symmetric, chirality, notes)


class _ArcDict:
    """``arc[j]``: distance from ``girdle`` down to ``j`` (lazy, for chain stopping)."""

    def __init__(self, P, par, girdle):
        self.P, self.par, self.g = P, par, girdle

    def __getitem__(self, j):
        return _path_len(self.P, self.par, self.g, j)


def _path_len(P, par, a, j):
    """Length of the tree path from ancestor ``a`` down to ``j``."""
    s = 0.0
    while j != a and j >= 0:
        s += float(np.linalg.norm(P[j] - P[par[j]]))
        j = par[j]
    return s


def _chain_len(P, start, chain, names):
    """Arc length from ``start`` along ``chain`` to its last joint that is not an end marker."""
    last = len(chain) - 1
    while last > 0 and names[chain[last]].end:  # Mixamo's HeadTop_End: a marker, not a bone
        last -= 1
    pts = [P[start]] + [P[j] for j in chain[:last + 1]]
    return float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))


def _limb_is_fore(names, d):
    """Do a limb pair's names say arm (fore) rather than leg (hind)?"""
    fore = {"clavicle", "upperarm", "forearm", "hand", "finger", "thumb"}
    hindc = {"thigh", "shin", "foot", "toe"}
    f = sum(names[j].concept in fore for c in d["chains"] for j in c)
    h = sum(names[j].concept in hindc for c in d["chains"] for j in c)
    return f > h
