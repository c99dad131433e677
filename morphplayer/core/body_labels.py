"""Anatomical labels for every joint of a skeleton, from geometry, topology and motion.

:func:`label_body` names the bone that *starts* at each joint with one word of
a small anatomical vocabulary (the one of the labelled corpus,
``shared/data/corpus/README.md``): ``pelvis``, ``spine``, ``neck``, ``head``,
``clavicle``, ``upper_arm``, ``forearm``, ``hand``, ``finger``, ``thigh``,
``shin``, ``foot``, ``toe``, ``tail``, ``twist`` and ``extra`` (helpers, IK
targets and poles, control roots, face, props), with a side (+1 left, -1
right, 0 midline).  Quadrupeds use the arm words for their front legs
(scapula = clavicle, humerus = upper_arm, radius = forearm, paw = hand) and
the leg words for their hind legs (metatarsus = foot); a fish's pectoral fins
are arms.  Correspondence (:mod:`.suggest`) pairs joints whose labels agree,
so two skeletons of different conventions and species meet in one
vocabulary, and a user can read why a pair was made.

How, in steps (:mod:`.body_structure` does 1-3; names are never needed):

1. **Symmetry**: the mirror plane that maps most joints onto joints; joints
   off it are left or right, a midline joint whose whole subtree lies on one
   side is that limb's helper (CMU's ``LHipJoint`` at the pelvis).
2. **Limbs**: one-sided subtrees that reach far enough to be limbs (IK
   targets, poles and single control bones do not); *up* is opposite to
   where the limbs hang (snapped to the file's axes); the pair whose ends
   lie on the floor are the legs (hind legs: the pair farther from the head),
   the other the arms (front legs, fins).
3. **Facing**: a vote of cues (toes point forward, knee poles stand in front
   of the knees, a horizontal body has its head in front, the motion travels
   forward); ``left = up x forward``.  Side names only break a tie.
4. **Segments** (here): a limb chain is extended by an *IK effector* lying
   outside it (a game rig's foot under its own IK root) when the chain stops
   short of the floor; arms are anchored on their two longest consecutive
   bones (upper arm + forearm; the bone before is the clavicle, the one after
   the hand, then fingers), legs from the girdle out past helpers (short
   bones before the thigh): thigh, shin, foot, toe.
5. **Midline**: the pelvis is where legs and spine part; the spine runs to
   the joint the arms hang from; joints beyond the arm roots along the body's
   cranial axis are the neck, the head the last of them with a bone; other
   midline chains off the pelvis are tails.

numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .body_structure import BodyStructure, find_structure
from .hand_fans import finger_fans
from .naming import parse_names
from .skeleton import Skeleton
from .quat import cross1, norm1

__all__ = ["BodyLabels", "label_body"]

_ARM = ("clavicle", "upper_arm", "forearm", "hand")
_LEG = ("thigh", "shin", "foot", "toe")
_SIDED = {"clavicle", "upper_arm", "forearm", "hand", "finger", "thigh", "shin", "foot", "toe"}


@dataclass
class BodyLabels:
    """Per-joint labels of one skeleton (arrays are ``(J,)``).

    ``label``: vocabulary word per joint (module doc), without side;
    ``side``: +1 left, -1 right, 0 midline (:meth:`full` gives ``L_thigh``);
    ``order``: position along the joint's chain in ``[0, 1]`` (spine from
    the pelvis up, neck from the chest, tail from the pelvis, a limb from
    its girdle), used to pair chains of different lengths; ``limb``: limb
    chain id (-1 elsewhere); ``structure``: the :class:`BodyStructure`
    the labels were read from (body frame, limbs, floor).
    """
    skeleton: Skeleton
    label: list
    side: np.ndarray
    order: np.ndarray
    limb: np.ndarray
    structure: BodyStructure
    effectors: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    names: list = field(default_factory=list)  # parsed names (:func:`.naming.parse_names`), once per skeleton

    def full(self, j: int) -> str:
        lab, s = self.label[j], int(self.side[j])
        if lab.startswith("extra"):
            return "extra"  # "extra:hip" and the like: helpers, paired with their like only
        return (("L_" if s > 0 else "R_") + lab) if s and lab in _SIDED else lab

    def as_dict(self) -> dict:
        """``{joint name: label with side}`` (the corpus label files' form)."""
        return {n: self.full(j) for j, n in enumerate(self.skeleton.names)}


def label_body(skel: Skeleton, motion=None) -> BodyLabels:
    """Labels for every joint of ``skel`` (module doc).  ``motion``: optional
    :class:`~.motion.Motion` of it (the facing vote uses its travel)."""
    parsed = parse_names(skel.names)  # once: decoration is stripped per skeleton
    st = find_structure(skel, motion, parsed)
    J = skel.num_joints
    label = ["extra"] * J
    side = st.side.copy()
    order = np.zeros(J)
    limb = np.full(J, -1)
    effector_of = _ik_effectors(st)
    effectors = sorted(effector_of.values())
    for lid, lm in enumerate(st.limbs):
        if lm.cls not in ("leg", "arm"):
            continue
        chain = lm.chain + ([effector_of[lid]] if lid in effector_of else [])
        seq = _segments(st, chain, lm.cls, lm.helpers, parsed)
        for k, (j, lab) in enumerate(zip(chain, seq)):
            label[j], limb[j], side[j] = lab, lid, lm.side
            order[j] = k / max(len(chain) - 1, 1)
        _branches(st, lm, chain, seq, label, side, limb, order, lid)
    _midline(st, label, order, parsed)
    _metacarpals(st, label)
    finger_fans(st, label, parsed)  # fan bones past the palm, or named fingers
    _digit_order(st, label, order)
    return BodyLabels(skel, label, side, order, limb, st, effectors, list(st.notes), parsed)


# ---------------------------------------------------------------- limbs
def _ik_effectors(st: BodyStructure) -> dict:
    """``{limb index: joint}``: effectors outside their limb's chain (a game
    rig's foot or hoof under its own IK root), for grounded limbs: the lowest
    joint of a loose subtree at the floor, on the limb's side, at the chain's
    end (or, when the chain stops short of the floor, near where it would
    end).  Assigned nearest first, one effector a limb and a limb an effector
    (a long-armed figure's hands near the floor do not take its feet)."""
    P, up = st.P, st.up
    cands = []
    for lid, lm in enumerate(st.limbs):
        if lm.cls not in ("leg", "arm") or not lm.grounded:
            continue
        chain = lm.chain
        last = chain[-1]
        end = st.bone_end(last, chain)
        real_end = st.tip[last] if st.has_tip[last] else P[last]
        reaches = min(float(P[last] @ up), float(real_end @ up)) - st.floor < 0.1 * st.height
        # A chain on the floor takes only an effector on its end; one that stops
        # short, one within its reach (or a bone and a half of its last bone).
        last_bone = float(norm1(P[last] - P[chain[-2]])) if len(chain) > 1 else lm.reach
        limit = 0.15 * lm.reach if reaches else max(0.6 * lm.reach, 1.5 * last_bone)
        for j in st.loose:
            sub = st.subtree(j)
            low = min(sub, key=lambda k: P[k] @ up)
            if P[low] @ up - st.floor > 0.12 * st.height:
                continue  # not at the floor: a pole or a hand control
            if np.sign((P[low] - st.centre) @ st.left) != lm.side:
                continue
            d = float(norm1(P[j] - end))
            if d <= limit:
                cands.append((d, lid, int(low)))
    # Each effector belongs to the nearest chain end; each chain takes its nearest effector.
    nearest = {}
    for d, lid, low in sorted(cands):
        nearest.setdefault(low, lid)
    out = {}
    for d, lid, low in sorted(cands):
        if nearest[low] == lid and lid not in out:
            out[lid] = low
    return out


def _segments(st: BodyStructure, chain, cls, helpers, names) -> list:
    """Labels along a limb chain from the girdle out (module doc, step 4).

    Twist bones that split one bone into two collinear parts (Daz's
    ``lShldrTwist``, MakeHuman's ``upperarm02``) are no segment of their own:
    where the name says so (a twist word, or the parent's name with another
    number) and the geometry agrees (straight on with its parent bone), the
    joint is a ``twist`` and the sequence goes on past it.  Geometry alone
    cannot tell a split bone from a straight knee in one rest pose."""
    parsed = [names[j] for j in chain]
    twist = [False] * len(chain)
    for i in range(1, len(chain)):
        # A twist: named so (Daz's lShldrTwist), or a second joint of the same
        # bone (MakeHuman's upperleg01 -> upperleg02), straight on from its parent.
        # (Only in a chain longer than its segments: a spider's FrontLeg2 ->
        # FrontLeg3 are two segments of a three-segment leg, not one split.)
        split = (len(chain) - helpers > 4 and parsed[i].concept in ("thigh", "shin", "upperarm", "forearm")
                 and parsed[i].concept == parsed[i - 1].concept
                 and parsed[i].words == parsed[i - 1].words and parsed[i].numbers != parsed[i - 1].numbers)
        if (parsed[i].helper or split) and not parsed[i].end:
            a, b = st.bone_vector(chain[i - 1], chain), st.bone_vector(chain[i], chain)
            if a is not None and b is not None and norm1(a) > 0 and norm1(b) > 0:
                if float(a @ b) / (norm1(a) * norm1(b)) > 0.95:
                    twist[i] = True
    keep = [j for j, t in zip(chain, twist) if not t]
    helpers -= sum(twist[:helpers])  # (the helpers counted on the whole chain)
    labs = iter(_segments_plain(st, keep, cls, helpers))
    out = ["twist" if t else next(labs) for t in twist]
    # A bare leaf at the end of the digits (Mixamo's Toe_End): an end marker.
    last = chain[-1]
    if out[-1] in ("finger", "toe") and len(out) > 1 and out[-2] == out[-1] \
            and not st.children[last] and not st.has_tip[last] and parsed[-1].end:
        out[-1] = "extra"  # a bare leaf named as an end (HandIndex_End, Toe0Nub)
    return out


def _segments_plain(st: BodyStructure, chain, cls, helpers) -> list:
    n = len(chain)
    lens = np.array([st.bone_length(j, chain) for j in chain])
    out = ["extra"] * n
    k = helpers  # midline helpers pulled into the limb (CMU's LHipJoint)
    while k < n - 1 and lens[k] < 0.02 * lens.sum():
        k += 1  # zero-length joints sitting on their parent
    if cls == "arm":
        # Anchor: the longest two consecutive bones are the upper arm and forearm.
        if n - k >= 2:
            pair = max(range(k, n - 1), key=lambda i: lens[i] + lens[i + 1] - 1e-9 * i)
        else:
            pair = k
        if pair >= 1:
            out[pair - 1] = "clavicle"  # even a helper-placed one (CMU's LeftShoulder sits on the spine)
        for i in range(pair - 1):
            out[i] = "extra:shoulder"
        # A clavicle split in two (MakeHuman's clavicle -> shoulder01): the
        # bones just before it that run across the body, as a clavicle does,
        # are clavicle too; a helper pointing elsewhere (MHX's __Clavicle) is not.
        i = pair - 2
        while i >= k and lens[i] >= 0.02 * lens.sum():
            b = st.bone_vector(chain[i], chain)
            if b is None or abs(float(b @ st.left)) < 0.8 * lens[i]:
                break
            out[i] = "clavicle"
            i -= 1
        seq = ["upper_arm", "forearm", "hand"]
        for i in range(pair, n):
            out[i] = seq[i - pair] if i - pair < 3 else "finger"
        return out
    # Legs: helpers are short bones before the thigh (across the body or tiny).
    while k + 1 < n - 1:
        b = st.bone_vector(chain[k], chain)
        lateral = b is not None and abs(float(b @ st.left)) > 0.6 * lens[k]
        if lens[k] < 0.4 * lens[k + 1] or (lateral and lens[k] < 0.6 * lens[k + 1]):
            k += 1
        else:
            break
    # Thigh, shin, then the foot: every joint up to the one standing on the
    # floor (the ball of a foot, a paw), where the toes start.  Rigs that
    # split the foot (Daz's lMetatarsals) keep both parts in the foot.
    for i in range(k, min(k + 3, n)):
        out[i] = _LEG[i - k]
    if k + 2 < n:
        ankle = float(st.P[chain[k + 2]] @ st.up) - st.floor
        toes = False
        for i in range(k + 3, n):
            # Down at the floor next to the ankle's height: the ball of the foot.
            toes = toes or float(st.P[chain[i]] @ st.up) - st.floor < 0.35 * ankle or i == n - 1
            out[i] = "toe" if toes else "foot"
    for i in range(k):
        out[i] = "extra:hip"  # helpers between the pelvis and the thigh
    return out


def _branches(st, lm, chain, seq, label, side, limb, order, lid):
    """Joints of the limb off its main chain: fingers/toes beyond the hand or
    foot; at the wrist, bones next to the hand (parallel palm bones, a thumb
    hanging from the forearm's end); twist bones along the arm or leg; other
    helpers."""
    term = "hand" if lm.cls == "arm" else "foot"
    digit = "finger" if lm.cls == "arm" else "toe"
    tpos = seq.index(term) if term in seq else len(seq)
    on = set(chain)
    P = st.P
    tol = 1e-3 * st.size
    for k, j in enumerate(chain):
        for c in st.children[j]:
            if c in on:
                continue
            sub = st.subtree(c)
            if k >= tpos:
                labs = {d: digit for d in sub}
            elif seq[k] != "extra" and _collinear(P, j, c, chain, k):
                labs = {d: ("twist" if d == c else "extra") for d in sub}
            elif lm.cls == "arm" and tpos < len(chain) and k == tpos - 1 \
                    and norm1(P[c] - P[chain[tpos]]) < norm1(P[c] - P[j]):
                # At the wrist, off the forearm's line: beside the hand (a thumb
                # hanging from the forearm, parallel palm bones).
                same = norm1(P[c] - P[chain[tpos]]) < tol
                labs = {d: (term if (same and d == c) else digit) for d in sub}
            else:
                labs = {d: "extra" for d in sub}
            for d, lab in labs.items():
                label[d], side[d], limb[d], order[d] = lab, lm.side, lid, 1.0


def _collinear(P, j, d, chain, k):
    """Does branch joint ``d`` lie along the chain's bone from ``chain[k]``?"""
    b = P[chain[k + 1]] - P[j] if k + 1 < len(chain) else None
    if b is None:
        return False
    v = P[d] - P[j]
    nb = float(norm1(b))
    if nb < 1e-12:
        return False
    # Inside the bone, short of its end: a joint at the end is the next
    # segment's sibling (parallel palm bones), not a twist bone.
    along = float(v @ b) / nb
    return float(norm1(cross1(b / nb, v))) < 0.1 * nb and 0 < along < 0.95 * nb


# ---------------------------------------------------------------- midline
def _midline(st: BodyStructure, label, order, parsed):
    if st.legless:
        return _midline_legless(st, label, order)
    P = st.P
    pelvis = st.pelvis
    if pelvis is not None:
        label[pelvis] = "pelvis"
    spine, rest = st.spine_path, st.head_path
    arms = [lm for lm in st.limbs if lm.cls == "arm"]
    top = st.cranial
    base = P[pelvis] if pelvis is not None else (P[spine[0]] if spine else P[0])
    # Where the arms leave the body along the cranial axis (their first real joint).
    arm_level = None
    if arms:
        arm_level = float(np.mean([(P[lm.chain[0]] - base) @ top
                                   for lm in arms]))
    margin = 0.02 * st.size
    spine_j, neck_j = [], []
    girdle = spine[-1] if spine else None
    sits = 1e-4 * st.size
    for j in spine + rest:
        t = float((P[j] - base) @ top)
        p = st.parents[j]
        if (j == girdle or p == girdle) and p >= 0 and rest and norm1(P[j] - P[p]) < sits:
            # A joint sitting on the top of the spine, leading on to the head,
            # starts the neck (CMU's Neck on Spine1, 3ds Max's Neck on Spine2).
            beyond = True
        elif j in spine:
            # The joint the arms hang from is the neck only when it lies clearly beyond them.
            beyond = arm_level is not None and j == spine[-1] and t > arm_level + margin
        else:
            # Beyond it: neck unless clearly behind the arm roots (a long ribcage):
            # by the margin, or by a quarter of its own bone (a frog's Shoulders,
            # whose bone carries the arm roots, in a figure that pole targets
            # make large).
            b = st.bone_length(j)
            beyond = arm_level is None or t > arm_level - (min(margin, 0.25 * b) if b > 0 else margin)
        (neck_j if beyond else spine_j).append(j)
    spine_j = _drop_detours(st, spine_j)
    # The head: the last joint of the head path with a bone (a leaf without an
    # end site is an end marker); fish and snakes: the far end of the body.
    head = None
    if neck_j:
        head = neck_j[-1]
        if len(neck_j) > 1 and not st.children[head] and not st.has_tip[head] and parsed[head].end:
            head = neck_j[-2]  # HeadTop_End and its kind: a marker, not a bone
        # Two joints on one place past the neck's first bone (a head pivot under
        # a helper: Godot's headtracker -> head): the head starts there; the
        # joint with no bone of its own and those beyond the head are extras.
        for i in range(1, len(neck_j) - 1):
            k, nxt = neck_j[i], neck_j[i + 1]
            if st.parents[nxt] == k and (st.children[nxt] or st.has_tip[nxt]) \
                    and norm1(P[nxt] - P[k]) < 0.01 * st.size:
                head, neck_j = nxt, neck_j[:i] + neck_j[i + 1:]
                break
    for j, o in zip(spine_j, _arc_order(P, [pelvis if pelvis is not None else spine_j[0]] + spine_j)[1:]):
        label[j] = "spine"
        order[j] = o
    necks = [j for j in neck_j if j != head and (head is None or neck_j.index(j) < neck_j.index(head))]
    neck_base = spine_j[-1] if spine_j else (pelvis if pelvis is not None else (necks[0] if necks else None))
    for j, o in zip(necks, _arc_order(P, [neck_base] + necks + ([head] if head is not None else []))[1:]):
        label[j] = "neck"
        order[j] = o
    if head is not None:
        label[head] = "head"
    for chain in st.tails:
        for j, o in zip(chain, _arc_order(P, [pelvis] + chain)[1:]):
            label[j] = "tail"
            order[j] = o


def _drop_detours(st, spine_j):
    """Spine joints that step out and straight back (Second Life's mSpine1..4:
    a joint, then a child back on the grandparent's place) carry no bone.
    Taken bottom-up, one detour at a time (T -> T+c -> T -> T+c reads as one
    detour and a real bone)."""
    P, par = st.P, st.parents
    tol = 1e-4 * st.size
    drop = set()
    for j in spine_j:
        p = int(par[j])
        g = int(par[p]) if p >= 0 else -1
        if g < 0 or p in drop or j in drop:
            continue
        if norm1(P[j] - P[g]) < tol and norm1(P[j] - P[p]) > tol:
            drop.update((j, p))
    return [j for j in spine_j if j not in drop]



def _midline_legless(st: BodyStructure, label, order):
    """A fish's or a snake's body, head first (:func:`.body_structure`): the
    head, the trunk (spine) over the front 60% of its length, the tail behind;
    the skeleton's root on the path is a control, not a bone."""
    path = st.head_path
    if not path:
        return
    P = st.P
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P[path], axis=0), axis=1))])
    total = max(float(arc[-1]), 1e-12)
    label[path[0]] = "head"
    trunk = [j for j, a in zip(path[1:], arc[1:]) if a / total <= 0.7]
    tail = [j for j, a in zip(path[1:], arc[1:]) if a / total > 0.7]
    for j in trunk:
        label[j], order[j] = "spine", float(arc[path.index(j)]) / total
    for j in tail:
        label[j], order[j] = "tail", float(arc[path.index(j)]) / total
    for j in path[1:]:
        if st.parents[j] < 0:
            label[j] = "extra"


def _arc_order(P, path):
    """Arc length along ``path`` (joint indices; the first is the chain's base,
    None skipped), normalised to end at 1: where each joint sits along it, so
    chains of different joint counts are compared by place, not by index."""
    path = [j for j in path if j is not None]
    if len(path) < 2:
        return [1.0] * len(path)
    # On floats: np.linalg.norm's row sums of squares and np.cumsum both add
    # left to right, so these are its bits, without ~5 numpy calls a chain.
    pts = P[path].tolist()
    arc, s = [0.0], 0.0
    for (a0, a1, a2), (b0, b1, b2) in zip(pts, pts[1:]):
        d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
        s = s + math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        arc.append(s)
    total = arc[-1]
    if total <= 1e-12:
        return list(np.linspace(0.0, 1.0, len(path)))
    return [a / total for a in arc]


def _digit_order(st: BodyStructure, label, order):
    """Fingers and toes: distance from their hand or foot along the tree, in
    lengths of the limb bone before it (forearm, shin), a measure every rig of
    a hand shares, so a finger base on the wrist sits at 0 and knuckles of two
    rigs line up whatever markers either puts at the tips."""
    P, par = st.P, st.parents
    for j in range(len(label)):
        if label[j] not in ("finger", "toe"):
            continue
        d, q = 0.0, j
        while q >= 0 and label[q] in ("finger", "toe", "extra") and par[q] >= 0:
            d += float(norm1(P[q] - P[par[q]]))
            q = par[q]
            if label[q] in ("hand", "foot"):
                break
        if q < 0 or par[q] < 0:
            order[j] = d
            continue
        unit = float(norm1(P[q] - P[par[q]]))  # the forearm or shin ends at the hand or foot
        order[j] = d / max(unit, 1e-9 * st.size)


def _metacarpals(st: BodyStructure, label):
    """Digits that start inside the palm or the sole.  A finger has three
    phalanges, so a digit of four or more bones from the hand (MakeHuman's
    metacarpal2 -> finger2-1..3) starts with a metacarpal, labelled hand; a
    toe has two or three, so on a foot with three or more digits, a digit of
    three or more bones starts with a metatarsal, labelled foot.  End markers
    (bare leaves, Mixamo's HandIndex4) carry no bone and do not count."""
    for h in range(len(label)):
        if label[h] not in ("hand", "foot"):
            continue
        digit = "finger" if label[h] == "hand" else "toe"
        chains = []
        for c in st.children[h]:
            if label[c] != digit:
                continue
            k, bones = c, 0
            while True:
                if st.children[k] or st.has_tip[k]:
                    bones += 1
                kids = [q for q in st.children[k] if label[q] == digit]
                if not kids:
                    break
                k = max(kids, key=lambda q: len(st.subtree(q)))
            chains.append((c, bones))
        need = 4 if digit == "finger" else (3 if len(chains) >= 3 else 99)
        for c, bones in chains:
            if bones >= need:
                label[c] = label[h]
